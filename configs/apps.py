from django.apps import AppConfig


class ConfigsConfig(AppConfig):
    name = "configs"
    verbose_name = "Light configurations"

    def ready(self):
        # The listener's handlers for fPort 1/2 reports and downlink events (see nodes.uplinks).
        from configs import uplinks  # noqa: F401
        from configs.delivery import fail_unfinished_of_retired
        from nodes.signals import node_retired

        node_retired.connect(fail_unfinished_of_retired, dispatch_uid="configs-fail-unfinished-of-retired")
