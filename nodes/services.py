"""Operations on the node inventory that the API, the admin and the portal call.

Each one validates, writes in a transaction and leaves a trace event, so every
client of the platform behaves the same way.
"""

from __future__ import annotations

import logging

from django.core.exceptions import ValidationError
from django.db import IntegrityError, transaction

from nodes.choices import Role
from nodes.models import Membership, Node, Testbed
from nodes.network_servers import (
    Device,
    DeviceRefused,
    NetworkServerError,
    NotConfigured,
    get_network_server,
    normalize_app_key,
)
from vlp_site.trace.choices import Level
from vlp_site.trace.services import emit

logger = logging.getLogger("vlp.nodes")

NODE_FIELDS = ("name", "dev_eui", "join_eui", "description", "x", "y", "z", "enabled")


def _save_validated(node: Node) -> None:
    # full_clean normalises EUIs and turns constraint clashes into field messages.
    node.full_clean()
    try:
        node.save()
    except IntegrityError as exc:  # a concurrent request took the name or DevEUI
        raise ValidationError({"dev_eui": ["A node with this DevEUI or name already exists."]}) from exc


@transaction.atomic
def add_node(*, testbed: Testbed, user, **fields) -> Node:
    """Add a node to our inventory (the device already exists in the network server)."""
    node = Node(testbed=testbed, created_by=user if getattr(user, "is_authenticated", False) else None, **fields)
    _save_validated(node)
    emit(
        testbed,
        "node.added",
        f"Node {node.name} ({node.dev_eui}) added to the inventory.",
        actor=user,
        data={"dev_eui": node.dev_eui},
    )
    return node


@transaction.atomic
def update_node(node: Node, *, user, **fields) -> Node:
    changed = {}
    for key, value in fields.items():
        if key not in NODE_FIELDS:
            raise ValueError(f"{key} is not an editable node field")
        if getattr(node, key) != value:
            changed[key] = value
            setattr(node, key, value)
    if not changed:
        return node
    _save_validated(node)
    described = ", ".join(f"{key}={getattr(node, key)!r}" for key in changed)
    emit(
        node.testbed,
        "node.updated",
        f"Node {node.name} ({node.dev_eui}) changed: {described}.",
        actor=user,
        data={"dev_eui": node.dev_eui, "fields": sorted(changed)},
    )
    return node


def create_node(*, testbed: Testbed, user, app_key: str, **fields) -> Node:
    """Create the device in the network server and the node in our inventory, in one request.

    Everything is validated first. If the network server refuses, nothing is saved
    (``ValidationError`` on ``network_server``, or ``NetworkServerUnavailable``); if
    our save fails after the network server accepted, the device is deleted from it
    again. The AppKey goes to the network server and nowhere else: it is not stored,
    logged or traced.
    """
    node = Node(testbed=testbed, created_by=user if getattr(user, "is_authenticated", False) else None, **fields)
    node.full_clean()
    try:
        app_key = normalize_app_key(app_key)
    except ValueError as exc:
        raise ValidationError({"app_key": [str(exc)]}) from None
    ns = get_network_server()
    try:
        application_id = ns.application_id(testbed)
        ns.create_device(
            Device(application_id, node.dev_eui, node.name, join_eui=node.join_eui, description=node.description),
            app_key,
        )
    except (DeviceRefused, NotConfigured) as exc:
        raise ValidationError({"network_server": [str(exc)]}) from None
    try:
        with transaction.atomic():
            _save_validated(node)
            emit(
                testbed,
                "node.created",
                f"Node {node.name} ({node.dev_eui}) created in the network server ({ns.name}) and the inventory.",
                actor=user,
                data={"dev_eui": node.dev_eui, "network_server": ns.name},
            )
    except Exception:
        try:
            ns.delete_device(application_id, node.dev_eui)
        except NetworkServerError:
            logger.exception("node %s could not be saved and is left in the network server", node.dev_eui)
        raise
    return node


@transaction.atomic
def delete_node(node: Node, *, user) -> None:
    """Delete the node from our inventory and its device from the network server.

    A device the network server does not have is not an error; a network server that
    cannot be reached (``NetworkServerUnavailable``) or refuses leaves the node in place.
    """
    testbed, name, dev_eui = node.testbed, node.name, node.dev_eui
    node.delete()
    ns = get_network_server()
    try:
        application_id = ns.application_id(testbed)
    except NotConfigured:
        existed = False  # no application, so no device in the network server
    else:
        try:
            existed = ns.delete_device(application_id, dev_eui)
        except DeviceRefused as exc:
            raise ValidationError({"network_server": [str(exc)]}) from None
    where = f"the inventory and the network server ({ns.name})" if existed else "the inventory"
    emit(
        testbed,
        "node.deleted",
        f"Node {name} ({dev_eui}) deleted from {where}.",
        actor=user,
        level=Level.WARNING,
        data={"dev_eui": dev_eui, "in_network_server": existed},
    )


LAST_MANAGER = "A testbed keeps at least one manager."


def _lock_testbed(testbed: Testbed) -> None:
    # Membership changes of one testbed take turns: the "one manager left" check and the
    # change it allows are one step, or two managers demoting each other leave none.
    # (SQLite has no row locks; its write transactions, begun IMMEDIATE, take turns anyway.)
    Testbed.objects.select_for_update().filter(pk=testbed.pk).first()


def _keep_a_manager(membership: Membership) -> None:
    others = Membership.objects.filter(testbed_id=membership.testbed_id, role=Role.MANAGER).exclude(pk=membership.pk)
    if not others.exists():
        raise ValidationError({"role": [LAST_MANAGER]})


@transaction.atomic
def set_membership(*, testbed: Testbed, member, role: str, user) -> Membership:
    """Add a member to the testbed or change their role; the testbed keeps a manager."""
    if role not in Role.values:
        raise ValidationError({"role": [f"{role!r} is not one of {', '.join(Role.values)}."]})
    _lock_testbed(testbed)
    membership, created = Membership.objects.get_or_create(testbed=testbed, user=member, defaults={"role": role})
    if not created:
        if membership.role == role:
            return membership
        if membership.role == Role.MANAGER:
            _keep_a_manager(membership)
        membership.role = role
        membership.save(update_fields=["role"])
    verb = "joined" if created else "is now"
    emit(
        testbed,
        "member.changed",
        f"{member.username} {verb} {role} of {testbed.name}.",
        actor=user,
        data={"user": member.username, "role": role},
    )
    return membership


@transaction.atomic
def remove_membership(membership: Membership, *, user) -> None:
    """Remove a member; the testbed keeps a manager."""
    testbed, username = membership.testbed, membership.user.username
    _lock_testbed(testbed)
    current = Membership.objects.filter(pk=membership.pk).first()
    if current is None:
        return  # removed meanwhile
    if current.role == Role.MANAGER:
        _keep_a_manager(current)
    current.delete()
    emit(testbed, "member.removed", f"{username} removed from {testbed.name}.", actor=user, data={"user": username})
