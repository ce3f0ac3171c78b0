"""The portal's pages, in the order of the navigation bar (URL names in ``portal.urls``)."""

PAGES = (
    ("overview", "Overview"),
    ("configure", "Configuration"),
    ("nodes", "Nodes"),
    ("detection", "Detection"),
    ("mqtt", "MQTT test"),
    ("trace", "Trace"),
    ("members", "Members"),
)
