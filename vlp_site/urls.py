from django.contrib import admin
from django.contrib.auth import views as auth_views
from django.urls import include, path, re_path
from drf_spectacular.views import SpectacularAPIView, SpectacularSwaggerView

from vlp_site.api import LogoutView, ObtainTokenView, api_not_found

api_v1 = [
    path("auth/token/", ObtainTokenView.as_view(), name="auth-token"),
    path("auth/logout/", LogoutView.as_view(), name="auth-logout"),
    path("", include("nodes.api.urls")),
    path("", include("configs.api.urls")),
    path("", include("vlp_site.mqtt.urls")),
    path("", include("detection.api.urls")),
    # Anything else below the API answers a JSON 404, as every API error does.
    re_path(r"^(?:.*/)?$", api_not_found),
]

urlpatterns = [
    path("admin/", admin.site.urls),
    path("accounts/login/", auth_views.LoginView.as_view(), name="login"),
    path("accounts/logout/", auth_views.LogoutView.as_view(), name="logout"),
    path("api/v1/", include(api_v1)),
    path("api/schema/", SpectacularAPIView.as_view(), name="schema"),
    path("api/docs/", SpectacularSwaggerView.as_view(url_name="schema"), name="api-docs"),
    path("api-auth/", include("rest_framework.urls")),
    # The portal last: its pages are what a person finds at every other path.
    path("", include("portal.urls")),
]

admin.site.site_header = "VLP testbed platform"
admin.site.site_title = "VLP admin"
