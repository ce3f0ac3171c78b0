from django.apps import AppConfig


class TraceConfig(AppConfig):
    name = "vlp_site.trace"
    label = "trace"
    verbose_name = "System trace"
