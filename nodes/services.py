"""Operations on the node inventory that the API, the admin and the portal call.

Each one validates, writes in a transaction and leaves a trace event, so every
client of the platform behaves the same way.
"""

from __future__ import annotations

from django.core.exceptions import ValidationError
from django.db import IntegrityError, transaction

from nodes.choices import Role
from nodes.models import Membership, Node, Testbed
from vlp_site.trace.choices import Level
from vlp_site.trace.services import emit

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


@transaction.atomic
def delete_node(node: Node, *, user) -> None:
    testbed, name, dev_eui = node.testbed, node.name, node.dev_eui
    node.delete()
    emit(
        testbed,
        "node.deleted",
        f"Node {name} ({dev_eui}) deleted.",
        actor=user,
        level=Level.WARNING,
        data={"dev_eui": dev_eui},
    )


@transaction.atomic
def set_membership(*, testbed: Testbed, member, role: str, user) -> Membership:
    """Add a member to the testbed or change their role."""
    if role not in Role.values:
        raise ValidationError({"role": [f"{role!r} is not one of {', '.join(Role.values)}."]})
    membership, created = Membership.objects.get_or_create(testbed=testbed, user=member, defaults={"role": role})
    if not created:
        if membership.role == role:
            return membership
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
    testbed, username = membership.testbed, membership.user.username
    membership.delete()
    emit(testbed, "member.removed", f"{username} removed from {testbed.name}.", actor=user, data={"user": username})
