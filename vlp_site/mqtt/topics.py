"""MQTT topic names and filters (MQTT 3.1.1 §4.7), and the console's prefix rule."""

from __future__ import annotations

MAX_TOPIC_BYTES = 65535


class TopicError(ValueError):
    """A topic or filter that is invalid, or outside what the user may touch."""


def check_filter(topic_filter: str) -> str:
    """A valid subscription filter: ``+`` fills a whole level, ``#`` only the last one."""
    _check_common(topic_filter, "filter")
    levels = topic_filter.split("/")
    for index, level in enumerate(levels):
        if "#" in level and (level != "#" or index != len(levels) - 1):
            raise TopicError("'#' must be a whole level and the last one")
        if "+" in level and level != "+":
            raise TopicError("'+' must be a whole level")
    return topic_filter


def check_subscription(topic_filter: str) -> str:
    """A filter the platform's own clients may subscribe to: a valid filter, optionally
    as a shared subscription ``$share/{group}/{filter}`` (MQTT 5 §4.8.2)."""
    plain = topic_filter
    if isinstance(topic_filter, str) and topic_filter.startswith("$share/"):
        group, _, plain = topic_filter[len("$share/") :].partition("/")
        if not group or "+" in group or "#" in group or not plain:
            raise TopicError("a shared subscription is $share/{group}/{filter}, the group without wildcards")
    check_filter(plain)
    return topic_filter


def check_topic(topic: str) -> str:
    """A valid topic to publish to: no wildcards."""
    _check_common(topic, "topic")
    if "+" in topic or "#" in topic:
        raise TopicError("a topic to publish to has no wildcards ('+', '#')")
    return topic


def _check_common(value: str, what: str) -> None:
    if not isinstance(value, str) or value == "":
        raise TopicError(f"the {what} must be a non-empty string")
    if "\x00" in value:
        raise TopicError(f"the {what} must not contain NUL")
    if len(value.encode("utf-8")) > MAX_TOPIC_BYTES:
        raise TopicError(f"the {what} is longer than {MAX_TOPIC_BYTES} bytes")
    if value.startswith("$"):
        raise TopicError(f"the {what} must not start with '$' (broker-internal topics)")


def check_within(value: str, prefix: str) -> str:
    """``value`` (a topic or filter) must lie below ``prefix``, which holds no wildcards itself."""
    if not prefix:
        return value
    if not value.startswith(prefix):
        raise TopicError(f"only topics below {prefix!r} are allowed here")
    return value
