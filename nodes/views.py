from django.shortcuts import render

from nodes.access import visible_testbeds


def home(request):
    """The portal's landing page: your testbeds and where to go next."""
    testbeds = visible_testbeds(request.user).order_by("name") if request.user.is_authenticated else []
    return render(request, "home.html", {"testbeds": testbeds})
