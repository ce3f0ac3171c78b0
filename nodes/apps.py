from django.apps import AppConfig


class NodesConfig(AppConfig):
    name = "nodes"
    verbose_name = "Node inventory"

    def ready(self):
        from nodes.sockets.access import connect_signals

        connect_signals()
