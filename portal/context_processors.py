"""The navigation bar of every portal page: the testbed's pages, once a page names a testbed."""

from __future__ import annotations

from django.urls import NoReverseMatch, reverse

from portal.navigation import PAGES


def navigation(request):
    match = getattr(request, "resolver_match", None)
    slug = match.kwargs.get("slug") if match and match.namespace == "portal" else None
    if not slug:
        return {"portal_pages": []}
    pages = []
    for name, label in PAGES:
        try:
            url = reverse(f"portal:{name}", kwargs={"slug": slug})
        except NoReverseMatch:  # a page this build of the portal does not have
            continue
        pages.append({"name": name, "label": label, "url": url, "current": match.url_name == name})
    return {"portal_pages": pages, "portal_slug": slug}
