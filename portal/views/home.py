from django.shortcuts import render

from nodes.access import role_in, visible_testbeds_with_role


def home(request):
    """The landing page: the testbeds you belong to, with your role in each."""
    testbeds = []
    if request.user.is_authenticated:
        for testbed in visible_testbeds_with_role(request.user).order_by("name"):
            testbeds.append({"testbed": testbed, "role": role_in(request.user, testbed)})
    return render(request, "portal/home.html", {"testbeds": testbeds})
