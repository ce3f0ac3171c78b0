"""The admin shows a capture's frames to staff allowed to view captures, and nobody else."""

import cv2
import numpy as np
import pytest
from django.core.files.base import ContentFile

from detection.models import Capture


@pytest.fixture
def capture(settings, tmp_path, testbed):
    settings.MEDIA_ROOT = tmp_path / "media"
    ok, png = cv2.imencode(".png", np.full((6, 8), 200, np.uint8))
    capture = Capture(testbed=testbed, source="upload")
    capture.frame.save("frame.png", ContentFile(png.tobytes()), save=False)
    capture.annotated.save("annotated.html", ContentFile(b"<script>alert(1)</script>"), save=False)
    capture.save()
    return capture


@pytest.fixture
def superuser(users):
    users["staff"].is_superuser = True
    users["staff"].save()
    return users["staff"]


def test_the_capture_page_links_its_frame_to_an_admin_view_that_serves_it(client, superuser, capture):
    client.force_login(superuser)
    page = client.get(f"/admin/detection/capture/{capture.pk}/change/").content.decode()
    url = f"/admin/detection/capture/{capture.pk}/image/frame/"
    assert f'href="{url}"' in page
    response = client.get(url)
    assert response.status_code == 200 and response["Content-Type"] == "image/png"
    image = cv2.imdecode(np.frombuffer(response.content, np.uint8), cv2.IMREAD_GRAYSCALE)
    assert image.shape == (6, 8) and image[0, 0] == 200


def test_a_file_that_is_no_image_is_a_download_never_a_page(client, superuser, capture):
    client.force_login(superuser)
    response = client.get(f"/admin/detection/capture/{capture.pk}/image/annotated/")
    assert response["Content-Type"] == "application/octet-stream"
    assert response["Content-Disposition"].startswith("attachment")


def test_staff_without_the_view_permission_and_other_users_get_no_frame(client, users, capture):
    url = f"/admin/detection/capture/{capture.pk}/image/frame/"
    client.force_login(users["staff"])  # staff, but not allowed to view captures
    assert client.get(url).status_code == 403
    client.force_login(users["manager"])  # not staff: the admin's login page
    assert client.get(url).status_code == 302
    client.logout()
    assert client.get(url).status_code == 302


def test_media_files_have_no_public_url(client, superuser, capture):
    client.force_login(superuser)
    assert client.get(f"/media/{capture.frame.name}").status_code == 404
    assert client.get(f"/admin/detection/capture/{capture.pk}/image/nothing/").status_code == 404
