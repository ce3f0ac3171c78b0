"""Create the demo testbed and account that `make run` prints.

The demo password is made once and kept in ``DATA_DIR/demo-password`` (readable
by its owner only), so every `make run` prints the same login; a password you
give the account yourself (admin, ``changepassword``, ``seed_demo --password``)
is kept, not reset, and not printed again.
"""

import os
import secrets
from pathlib import Path

from django.conf import settings
from django.contrib.auth import get_user_model
from django.core.management.base import BaseCommand
from django.db import transaction

from nodes import services
from nodes.choices import Role
from nodes.models import Node, Testbed

# The thesis's testbed: three nodes on a 75 cm grid.
DEMO_NODES = [
    ("node-1", "70b3d57ed0000001", 0.0, 0.0),
    ("node-2", "70b3d57ed0000002", 0.75, 0.0),
    ("node-3", "70b3d57ed0000003", 0.0, 0.75),
]


class Command(BaseCommand):
    help = "Create (or refresh) the demo testbed with three nodes and a demo manager account; print the login."

    def add_arguments(self, parser):
        parser.add_argument("--username", default="demo")
        parser.add_argument(
            "--password",
            help="Set this password (later runs keep it, without printing it). Default: the one kept in DATA_DIR, "
            "made on the first run; an account whose password was changed keeps it.",
        )

    @transaction.atomic
    def handle(self, *args, username, password, **options):
        user, created = get_user_model().objects.get_or_create(username=username)
        # Staff, so the same account opens the Django admin.
        user.is_staff = user.is_superuser = True
        password = self.demo_password(user, created, password)
        user.save()
        testbed, created = Testbed.objects.get_or_create(
            slug="demo",
            defaults={"name": "Demo testbed", "description": "Three virtual nodes on a 75 cm grid, as in the thesis."},
        )
        services.set_membership(testbed=testbed, member=user, role=Role.MANAGER, user=user)
        for name, dev_eui, x, y in DEMO_NODES:
            if not Node.objects.filter(dev_eui=dev_eui).exists():
                services.add_node(testbed=testbed, user=user, name=name, dev_eui=dev_eui, x=x, y=y, z=2.5)
        self.stdout.write(self.style.SUCCESS(f"Demo testbed '{testbed.slug}' {'created' if created else 'ready'}."))
        if password is not None:
            self.stdout.write(f"Demo login: username {username!r}, password {password!r}")
        else:
            self.stdout.write(
                f"Demo login: username {username!r}, with the password you gave it "
                f"(`manage.py seed_demo --password …` sets a new one)"
            )

    def demo_password(self, user, created: bool, given: str | None) -> str | None:
        """Set the account's password as the docstring says; returns it, or None when the
        account keeps a password its owner gave it (which we cannot print)."""
        kept = kept_password()
        if given:
            # Not written to DATA_DIR: from now on the account keeps a password its owner gave it.
            # (Tests call seed_demo --password; they must not touch a developer's var/.)
            password = given
        elif kept and not created and user.check_password(kept):
            return kept  # as it was
        elif kept and not created and user.has_usable_password():
            return None  # changed by its owner since
        else:
            password = kept or keep_password(secrets.token_urlsafe(9))
        user.set_password(password)
        return password


def password_file() -> Path:
    return Path(settings.DATA_DIR) / "demo-password"


def kept_password() -> str | None:
    try:
        return password_file().read_text().strip() or None
    except FileNotFoundError:
        return None


def keep_password(password: str) -> str:
    path = password_file()
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(descriptor, "w") as file:
        file.write(password + "\n")
    return password
