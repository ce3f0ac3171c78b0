from django.core.exceptions import ValidationError
from django.http import Http404
from django.shortcuts import get_object_or_404
from drf_spectacular.utils import extend_schema
from rest_framework import generics, status
from rest_framework.exceptions import PermissionDenied
from rest_framework.parsers import FormParser, MultiPartParser
from rest_framework.response import Response
from rest_framework.views import APIView

from detection import services
from detection.api.serializers import (
    CameraSettingsSerializer,
    CaptureRequestSerializer,
    CaptureSerializer,
    DriveSerializer,
    PeriodicSerializer,
    RobotSerializer,
)
from detection.files import stored_image_response
from detection.imageio import ImageError
from detection.models import Capture, Robot
from detection.robot_client import RobotError
from nodes.access import has_role, visible_testbeds
from nodes.choices import Role
from vlp_site.parsers import JSONParser


class _TestbedScoped:
    """Views below ``testbeds/{slug}/``: the testbed must be visible (else 404)."""

    def get_testbed(self):
        if not hasattr(self, "_testbed"):
            self._testbed = get_object_or_404(visible_testbeds(self.request.user), slug=self.kwargs["slug"])
        return self._testbed

    def require(self, role: str, what: str) -> None:
        if not has_role(self.request.user, self.get_testbed(), role):
            raise PermissionDenied(f"Only the testbed's {role}s and above {what}.")

    def get_robot(self) -> Robot:
        robot = Robot.objects.filter(testbed=self.get_testbed()).first()
        if robot is None:
            raise Http404("This testbed has no robot yet.")
        return robot

    def command_robot(self, call) -> Response:
        """Send one command to the robot (a service, which traces it) and answer with what the robot said."""
        try:
            return Response(call(self.get_robot()))
        except RobotError as exc:
            return _robot_error(exc)


def _robot_error(exc: RobotError) -> Response:
    return Response({"detail": f"The robot did not answer as expected: {exc}"}, status=status.HTTP_502_BAD_GATEWAY)


class CaptureListView(_TestbedScoped, generics.ListCreateAPIView):
    """Frames of a testbed and what was found in them; operators upload a frame or fetch one from the robot."""

    serializer_class = CaptureSerializer
    parser_classes = [MultiPartParser, FormParser, JSONParser]
    filterset_fields = ["state", "source"]
    search_fields = []
    ordering_fields = ["created_at"]

    def get_queryset(self):
        if getattr(self, "swagger_fake_view", False):
            return Capture.objects.none()
        return Capture.objects.filter(testbed=self.get_testbed()).select_related("testbed", "created_by")

    @extend_schema(request=CaptureRequestSerializer, responses={202: CaptureSerializer})
    def post(self, request, *args, **kwargs):
        testbed = self.get_testbed()
        self.require(Role.OPERATOR, "take captures")
        incoming = CaptureRequestSerializer(data=request.data)
        incoming.is_valid(raise_exception=True)
        data = incoming.validated_data
        try:
            if data["source"] == "robot":
                capture = services.create_robot_capture(testbed=testbed, user=request.user, detector=data["detector"])
            else:
                upload = data["frame"]
                capture = services.create_upload_capture(
                    testbed=testbed,
                    user=request.user,
                    data=upload.read(),
                    filename=upload.name,
                    camera={key: data.get(key) for key in services.CAMERA_FIELDS},
                    detector=data["detector"],
                )
        except ImageError as exc:
            raise ValidationError({"frame": [str(exc)]}) from None
        except RobotError as exc:
            raise ValidationError({"source": [str(exc)]}) from None
        capture.refresh_from_db()  # an eager worker may already have run it
        return Response(CaptureSerializer(capture, context={"request": request}).data, status=status.HTTP_202_ACCEPTED)


class CaptureDetailView(_TestbedScoped, generics.RetrieveAPIView):
    serializer_class = CaptureSerializer

    def get_queryset(self):
        if getattr(self, "swagger_fake_view", False):
            return Capture.objects.none()
        return Capture.objects.filter(testbed=self.get_testbed()).select_related("testbed", "created_by")


class CaptureImageView(_TestbedScoped, APIView):
    """The frame or the annotated frame of a capture, for members of its testbed only."""

    @extend_schema(
        operation_id="v1_testbeds_captures_image",
        responses={(200, "image/png"): bytes, (200, "image/jpeg"): bytes},
    )
    def get(self, request, slug, pk, kind):
        capture = get_object_or_404(Capture.objects.filter(testbed=self.get_testbed()), pk=pk)
        stored = getattr(capture, kind)
        if not stored:
            raise Http404("No such image for this capture.")
        return stored_image_response(stored, f"capture-{capture.pk}-{kind}")


class RobotView(_TestbedScoped, APIView):
    """The testbed's robot: address and ceiling height (managers set them)."""

    @extend_schema(responses=RobotSerializer)
    def get(self, request, slug):
        return Response(RobotSerializer(self.get_robot()).data)

    @extend_schema(request=RobotSerializer, responses=RobotSerializer)
    def put(self, request, slug):
        testbed = self.get_testbed()
        self.require(Role.MANAGER, "set the robot")
        serializer = RobotSerializer(Robot.objects.filter(testbed=testbed).first(), data=request.data)
        serializer.is_valid(raise_exception=True)
        robot = services.set_robot(testbed, **serializer.validated_data, user=request.user)
        return Response(RobotSerializer(robot).data)


class RobotCameraView(_TestbedScoped, APIView):
    """The robot camera's settings, read from and written to the robot."""

    @extend_schema(responses=CameraSettingsSerializer)
    def get(self, request, slug):
        return self.command_robot(services.camera_settings)

    @extend_schema(request=CameraSettingsSerializer, responses=CameraSettingsSerializer)
    def put(self, request, slug):
        self.require(Role.OPERATOR, "change the camera")
        incoming = CameraSettingsSerializer(data=request.data)
        incoming.is_valid(raise_exception=True)
        settings = incoming.validated_data
        return self.command_robot(lambda robot: services.set_camera_settings(robot, settings, user=request.user))


class RobotDriveView(_TestbedScoped, APIView):
    @extend_schema(request=DriveSerializer, responses=None)
    def post(self, request, slug):
        self.require(Role.OPERATOR, "drive the robot")
        incoming = DriveSerializer(data=request.data)
        incoming.is_valid(raise_exception=True)
        command = incoming.validated_data
        return self.command_robot(lambda robot: services.drive_robot(robot, **command, user=request.user))


class RobotPeriodicView(_TestbedScoped, APIView):
    """Start (POST ``{period_s}``) or stop (DELETE) fetching and detecting a frame periodically."""

    @extend_schema(request=PeriodicSerializer, responses=RobotSerializer)
    def post(self, request, slug):
        self.require(Role.OPERATOR, "start periodic fetching")
        incoming = PeriodicSerializer(data=request.data)
        incoming.is_valid(raise_exception=True)
        robot = services.start_periodic(self.get_robot(), incoming.validated_data["period_s"], user=request.user)
        return Response(RobotSerializer(robot).data)

    @extend_schema(responses=RobotSerializer)
    def delete(self, request, slug):
        self.require(Role.OPERATOR, "stop periodic fetching")
        return Response(RobotSerializer(services.stop_periodic(self.get_robot(), user=request.user)).data)
