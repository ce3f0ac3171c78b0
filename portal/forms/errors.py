"""A service's refusal (a Django ``ValidationError``) onto the form field it names."""

from django.core.exceptions import ValidationError

# A refusal of the network server belongs beside the choice that asked it.
FIELD_OF_SERVICE_KEY = {"network_server": "mode"}


class ServiceErrorsMixin:
    def add_service_errors(self, error: ValidationError) -> None:
        if not hasattr(error, "error_dict"):
            self.add_error(None, error.messages)
            return
        for key, messages in error.message_dict.items():
            field = FIELD_OF_SERVICE_KEY.get(key, key)
            self.add_error(field if field in self.fields else None, messages)
