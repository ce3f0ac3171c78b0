"""Stored frames are served only as the image they are (issue: stored XSS through a capture)."""

import zlib

import cv2
import numpy as np
import pytest
from django.core.files.base import ContentFile
from django.core.files.uploadedfile import SimpleUploadedFile

from detection.models import Capture

SCRIPT = b"<html><script>alert(document.cookie)</script></html>"


@pytest.fixture
def media(settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    return tmp_path / "media"


def _chunk(kind: bytes, data: bytes) -> bytes:
    return len(data).to_bytes(4, "big") + kind + data + zlib.crc32(kind + data).to_bytes(4, "big")


def png_with_script() -> bytes:
    """A valid 32×32 PNG whose text chunk holds a script (what a browser sniffing HTML would run)."""
    ok, encoded = cv2.imencode(".png", np.full((32, 32), 128, np.uint8))
    assert ok
    data = encoded.tobytes()
    # tEXt goes right after IHDR (8-byte signature + 25-byte IHDR chunk).
    return data[:33] + _chunk(b"tEXt", b"Comment\x00" + SCRIPT) + data[33:]


def upload(client, name="evil.html", data=None, content_type="text/html"):
    body = {"frame": SimpleUploadedFile(name, data or png_with_script(), content_type=content_type)}
    return client.post("/api/v1/testbeds/lab-a/captures/", body, format="multipart")


def test_an_html_named_png_is_kept_under_our_name_and_served_as_png(client_for, users, testbed, media):
    response = upload(client_for(users["operator"]))
    assert response.status_code == 202, response.content
    capture = Capture.objects.get()
    assert capture.frame.name.endswith(".png") and "evil" not in capture.frame.name
    served = client_for(users["viewer"]).get(f"/api/v1/testbeds/lab-a/captures/{capture.pk}/frame/")
    assert served.status_code == 200
    assert served["Content-Type"] == "image/png"
    assert served["X-Content-Type-Options"] == "nosniff"
    assert served["Content-Disposition"] == f'inline; filename="capture-{capture.pk}-frame.png"'
    assert "sandbox" in served["Content-Security-Policy"]
    assert SCRIPT in served.content  # the bytes are kept as sent, only typed right


def test_a_frame_stored_under_an_html_name_is_still_served_as_its_image_type(client_for, users, testbed, media):
    capture = Capture(testbed=testbed, source="upload")
    capture.frame.save("legacy.html", ContentFile(png_with_script()))
    served = client_for(users["viewer"]).get(f"/api/v1/testbeds/lab-a/captures/{capture.pk}/frame/")
    assert served["Content-Type"] == "image/png"


def test_a_stored_file_that_is_no_image_is_a_download_of_opaque_bytes(client_for, users, testbed, media):
    capture = Capture(testbed=testbed, source="upload")
    capture.frame.save("page.html", ContentFile(SCRIPT))
    served = client_for(users["viewer"]).get(f"/api/v1/testbeds/lab-a/captures/{capture.pk}/frame/")
    assert served["Content-Type"] == "application/octet-stream"
    assert served["Content-Disposition"].startswith("attachment;")


def test_a_decodable_image_that_is_neither_png_nor_jpeg_is_refused(client_for, users, testbed, media):
    ok, bmp = cv2.imencode(".bmp", np.full((32, 32), 128, np.uint8))
    response = upload(client_for(users["operator"]), "frame.bmp", bmp.tobytes(), "image/bmp")
    assert response.status_code == 400 and "PNG and JPEG" in response.json()["frame"][0]
    assert not Capture.objects.exists()
    assert not [p for p in media.rglob("*") if p.is_file()]


def test_a_capture_that_cannot_be_saved_leaves_no_file_behind(client_for, users, testbed, media, monkeypatch):
    def refuse(*args, **kwargs):
        raise RuntimeError("database went away")

    monkeypatch.setattr(Capture, "save", refuse)
    with pytest.raises(RuntimeError):
        upload(client_for(users["operator"]), "frame.png", content_type="image/png")
    assert not [p for p in media.rglob("*") if p.is_file()]
