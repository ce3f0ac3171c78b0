"""The portal's pages, in the order of the navigation bar (URL names in ``portal.urls``)."""

from django.urls import reverse

PAGES = (
    ("overview", "Overview"),
    ("configure", "Configuration"),
    ("nodes", "Nodes"),
    ("detection", "Detection"),
    ("mqtt", "MQTT test"),
    ("trace", "Trace"),
    ("members", "Members"),
)


def page_urls(slug: str) -> dict[str, str]:
    """Each navigation page of the testbed ``slug``, by URL name (the bar's order)."""
    return {name: reverse(f"portal:{name}", kwargs={"slug": slug}) for name, _ in PAGES}
