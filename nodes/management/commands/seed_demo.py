"""Create the demo testbed and account that `make run` prints."""

import secrets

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
        parser.add_argument("--password", help="Default: a new random password on every run.")

    @transaction.atomic
    def handle(self, *args, username, password, **options):
        password = password or secrets.token_urlsafe(9)
        user, _ = get_user_model().objects.get_or_create(username=username)
        # Staff, so the same account opens the Django admin.
        user.is_staff = user.is_superuser = True
        user.set_password(password)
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
        self.stdout.write(f"Demo login: username {username!r}, password {password!r}")
