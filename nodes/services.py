"""Operations on the node inventory that the API, the admin and the portal call.

Each one validates, writes in a transaction and leaves a trace event, so every
client of the platform behaves the same way.
"""

from __future__ import annotations

import logging

from django.core.exceptions import ValidationError
from django.db import IntegrityError, transaction
from django.utils import timezone

from nodes.access import visible_testbeds
from nodes.choices import Role
from nodes.eui import normalize_eui
from nodes.models import Membership, Node, Testbed
from nodes.network_servers import (
    Device,
    DeviceRefused,
    NetworkServerError,
    NotConfigured,
    get_network_server,
    normalize_app_key,
)
from nodes.signals import node_retired
from vlp_site.trace.choices import Level
from vlp_site.trace.services import emit

logger = logging.getLogger("vlp.nodes")

DEV_EUI_UNAVAILABLE = "This DevEUI cannot be used here."
RETIRED_NODE_UNCHANGED = "A retired node is not changed; purge it to use its DevEUI again."
NODE_FIELDS = ("name", "dev_eui", "join_eui", "description", "x", "y", "z", "enabled")


def _save_validated(node: Node) -> None:
    # full_clean normalises EUIs and turns constraint clashes into field messages.
    node.full_clean()
    try:
        node.save()
    except IntegrityError as exc:  # a concurrent request took the name or DevEUI
        raise ValidationError({"dev_eui": [f"{DEV_EUI_UNAVAILABLE} (or the name is taken)"]}) from exc


def _refuse_a_taken_dev_eui(node: Node, user) -> None:
    """A DevEUI is unique over every testbed: say whose it is only to who may see that node.

    To anyone else the refusal says nothing of another testbed (``DEV_EUI_UNAVAILABLE``).
    """
    try:
        dev_eui = normalize_eui(node.dev_eui)
    except ValidationError:
        return  # full_clean says what is wrong with it
    holder = Node.objects.filter(dev_eui=dev_eui).select_related("testbed").first()
    if holder is None:
        return
    if not visible_testbeds(user).filter(pk=holder.testbed_id).exists():
        raise ValidationError({"dev_eui": [DEV_EUI_UNAVAILABLE]})
    state = "retired node" if holder.retired_at else "node"
    raise ValidationError(
        {"dev_eui": [f"The {state} {holder.name} of {holder.testbed.name} has this DevEUI already."]}
    )


@transaction.atomic
def add_node(*, testbed: Testbed, user, **fields) -> Node:
    """Add a node to our inventory (the device already exists in the network server)."""
    node = Node(testbed=testbed, created_by=user if getattr(user, "is_authenticated", False) else None, **fields)
    _refuse_a_taken_dev_eui(node, user)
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
    _refuse_a_taken_dev_eui(node, user)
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
def retire_node(node: Node, *, user) -> None:
    """Take the node out of service: its device leaves the network server, the node leaves
    every list and plan, its unfinished configurations fail, its history stays.

    A device the network server does not have is not an error; a network server that
    cannot be reached (``NetworkServerUnavailable``) or refuses leaves the node in service.
    """
    node = Node.objects.select_for_update().select_related("testbed").get(pk=node.pk)
    if node.retired_at is not None:
        return
    testbed = node.testbed
    node.retired_at, node.enabled = timezone.now(), False
    node.save(update_fields=["retired_at", "enabled"])
    existed = _delete_device(node)
    node_retired.send(sender=Node, node=node, user=user)
    where = f"the network server ({get_network_server().name}) and the inventory" if existed else "the inventory"
    emit(
        testbed,
        "node.retired",
        f"Node {node.name} ({node.dev_eui}) retired: removed from {where}; its history is kept.",
        actor=user,
        level=Level.WARNING,
        data={"dev_eui": node.dev_eui, "in_network_server": existed},
    )


@transaction.atomic
def purge_node(node: Node, *, user) -> int:
    """Erase the node and its whole configuration history (a manager's explicit choice);
    returns how many history rows went with it."""
    node = Node.objects.select_for_update().select_related("testbed").get(pk=node.pk)
    testbed, name, dev_eui = node.testbed, node.name, node.dev_eui
    existed = False if node.retired_at else _delete_device(node)
    if node.retired_at is None:
        node_retired.send(sender=Node, node=node, user=user)
    history, _ = node.configurations.all().delete()
    node.delete()
    emit(
        testbed,
        "node.purged",
        f"Node {name} ({dev_eui}) purged with its history ({history} row(s))"
        + (f"; removed from the network server ({get_network_server().name})." if existed else "."),
        actor=user,
        level=Level.WARNING,
        data={"dev_eui": dev_eui, "history_rows": history, "in_network_server": existed},
    )
    return history


def _delete_device(node: Node) -> bool:
    """Remove the node's device from the network server; whether it had one."""
    ns = get_network_server()
    try:
        application_id = ns.application_id(node.testbed)
    except NotConfigured:
        return False  # no application, so no device in the network server
    try:
        return ns.delete_device(application_id, node.dev_eui)
    except DeviceRefused as exc:
        raise ValidationError({"network_server": [str(exc)]}) from None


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


def add_member(*, testbed: Testbed, member, role: str, user) -> Membership:
    """Add a new member (``set_membership`` changes the role of one who is a member already)."""
    if Membership.objects.filter(testbed=testbed, user=member).exists():
        raise ValidationError({"username": [f"{member.username} is already a member; change their role instead."]})
    return set_membership(testbed=testbed, member=member, role=role, user=user)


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
