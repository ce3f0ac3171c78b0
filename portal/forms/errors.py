"""A service's refusal (a Django ``ValidationError``) onto the form field it names."""

from django.core.exceptions import NON_FIELD_ERRORS, ValidationError

# A refusal of the network server belongs beside the choice that asked it.
FIELD_OF_SERVICE_KEY = {"network_server": "mode"}


class ServiceErrorsMixin:
    # The form's field of a uniqueness the model checks with fields the form has not (a node's name
    # is unique in its testbed): its clash is told beside that field, not above the form.
    unique_together_field: str | None = None

    def add_service_errors(self, error: ValidationError) -> None:
        if not hasattr(error, "error_dict"):
            self.add_error(None, error.messages)
            return
        for key, errors in error.error_dict.items():
            for each in errors:
                field = FIELD_OF_SERVICE_KEY.get(key, key)
                if key == NON_FIELD_ERRORS and each.code == "unique_together" and self.unique_together_field:
                    field = self.unique_together_field
                self.add_error(field if field in self.fields else None, each.messages)
