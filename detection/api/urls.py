from django.urls import path, re_path

from detection.api import views

urlpatterns = [
    path("testbeds/<slug:slug>/captures/", views.CaptureListView.as_view(), name="capture-list"),
    path("testbeds/<slug:slug>/captures/<int:pk>/", views.CaptureDetailView.as_view(), name="capture-detail"),
    re_path(
        r"^testbeds/(?P<slug>[-\w]+)/captures/(?P<pk>\d+)/(?P<kind>frame|annotated)/$",
        views.CaptureImageView.as_view(),
        name="capture-image",
    ),
    path("testbeds/<slug:slug>/robot/", views.RobotView.as_view(), name="robot"),
    path("testbeds/<slug:slug>/robot/camera/", views.RobotCameraView.as_view(), name="robot-camera"),
    path("testbeds/<slug:slug>/robot/drive/", views.RobotDriveView.as_view(), name="robot-drive"),
    path("testbeds/<slug:slug>/robot/periodic/", views.RobotPeriodicView.as_view(), name="robot-periodic"),
]
