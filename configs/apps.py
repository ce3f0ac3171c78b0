from django.apps import AppConfig


class ConfigsConfig(AppConfig):
    name = "configs"
    verbose_name = "Light configurations"

    def ready(self):
        # The listener's handlers for fPort 1/2 reports and downlink events (see nodes.uplinks).
        from configs import uplinks  # noqa: F401
