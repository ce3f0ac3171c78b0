"""``{% status_indicator %}``: the broker, network server and robot lights of every page."""

from django import template

from portal.views.status import indicator_context

register = template.Library()


@register.inclusion_tag("portal/_status.html", takes_context=True)
def status_indicator(context):
    request = context.get("request")
    user = getattr(request, "user", None)
    if user is None or not user.is_authenticated:
        return {"lights": []}
    return indicator_context(user, context.get("place"))
