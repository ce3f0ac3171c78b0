from django.shortcuts import render

from nodes.choices import Role
from nodes.network_servers import NetworkServerError
from nodes.sockets.mqtt_console import MAX_PAYLOAD_BYTES, MAX_SUBSCRIPTIONS, console_prefix, example_command_topic
from portal.access import Place, testbed_page

MESSAGES_SHOWN = 200  # the console keeps the newest messages on the page


@testbed_page
def mqtt(request, place: Place):
    """The MQTT test console (thesis 5.6.3): subscribe and publish below the testbed's prefix.

    The page talks to the console socket (nodes/sockets/mqtt_console.py), which holds the
    rules: operators only, topics below the prefix, only command topics published, no
    retained messages. The page renders the prefix and the forms; mqtt.js does the rest.
    """
    context = {
        "place": place,
        "prefix": "",
        "example_command": "",
        "problem": "",
        "max_payload_bytes": MAX_PAYLOAD_BYTES,
        "max_subscriptions": MAX_SUBSCRIPTIONS,
        "messages_shown": MESSAGES_SHOWN,
        # The console's own rule (MqttConsoleConsumer.required_role): viewers may not subscribe either.
        "disabled_reason": place.reason(Role.OPERATOR),
    }
    try:
        context["prefix"] = console_prefix(place.testbed)
        context["example_command"] = example_command_topic(place.testbed)
    except NetworkServerError as exc:
        context["problem"] = str(exc)
        context["disabled_reason"] = context["disabled_reason"] or str(exc)
    return render(request, "portal/mqtt.html", context)
