from django.apps import AppConfig


class PortalConfig(AppConfig):
    """The web portal: server-rendered pages over the services of the apps below it."""

    name = "portal"
    verbose_name = "Web portal"
