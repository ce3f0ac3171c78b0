"""The navigation bar of every portal page: the testbed's pages, once a page names a testbed."""

from __future__ import annotations

from portal.navigation import PAGES, page_urls


def navigation(request):
    match = getattr(request, "resolver_match", None)
    slug = match.kwargs.get("slug") if match and match.namespace == "portal" else None
    if not slug:
        return {"portal_pages": []}
    urls = page_urls(slug)
    pages = [
        {"name": name, "label": label, "url": urls[name], "current": match.url_name == name} for name, label in PAGES
    ]
    return {"portal_pages": pages, "portal_slug": slug}
