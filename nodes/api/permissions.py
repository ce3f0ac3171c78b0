"""Object-level access by testbed membership (see ``nodes.access``)."""

from rest_framework.permissions import SAFE_METHODS, BasePermission

from nodes.access import has_role


class TestbedRolePermission(BasePermission):
    """Reads need membership (enforced by the view's scoped queryset); writes need ``view.write_role``.

    The view names the role an unsafe request needs (``write_role``) and how to
    reach an object's testbed (``testbed_of(obj)``, default ``obj.testbed_id``).
    """

    def has_permission(self, request, view) -> bool:
        return bool(request.user and request.user.is_authenticated)

    def has_object_permission(self, request, view, obj) -> bool:
        if request.method in SAFE_METHODS:
            return True
        testbed_of = getattr(view, "testbed_of", None)
        testbed_id = testbed_of(obj) if testbed_of else obj.testbed_id
        return has_role(request.user, testbed_id, view.write_role)
