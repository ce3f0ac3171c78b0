"""Infinity and NaN are refused at every boundary: API, admin form, database."""

import pytest
from django.db import IntegrityError, transaction

from detection.models import Robot
from nodes.models import Node

NON_FINITE_JSON = ["1e309", "-1e309", '"Infinity"', '"-Infinity"', '"nan"', '"NaN"']


def post_json(client, url, body: str, method="post"):
    return getattr(client, method)(url, body, content_type="application/json")


@pytest.mark.parametrize("literal", NON_FINITE_JSON)
def test_a_node_coordinate_that_is_not_finite_is_a_field_error(client_for, users, testbed, literal):
    client = client_for(users["manager"])
    body = f'{{"dev_eui": "70b3d57ed0000099", "name": "n", "testbed": "lab-a", "x": {literal}, "y": 0}}'
    response = post_json(client, "/api/v1/nodes/", body)
    assert response.status_code == 400 and "x" in response.json(), response.content
    assert not Node.objects.exists()


def test_a_coordinate_changed_to_infinity_is_refused_and_the_list_still_answers(client_for, users, nodes):
    client = client_for(users["manager"])
    response = post_json(client, f"/api/v1/nodes/{nodes[0].dev_eui}/", '{"y": 1e309}', method="patch")
    assert response.status_code == 400 and "y" in response.json()
    assert client.get("/api/v1/nodes/").status_code == 200


def test_the_node_admin_form_refuses_them(client, users, testbed):
    client.force_login(users["staff"].__class__.objects.create_superuser("root", password="pw-root"))
    form = {"testbed": testbed.pk, "name": "n", "dev_eui": "70b3d57ed0000099", "x": "inf", "y": "nan", "enabled": "on"}
    response = client.post("/admin/nodes/node/add/", form)
    assert response.status_code == 200 and not Node.objects.exists()  # the form again, with its errors


@pytest.mark.parametrize("value", [float("inf"), float("-inf"), 1e5])
def test_the_database_refuses_a_coordinate_out_of_range(nodes, value):
    with pytest.raises(IntegrityError), transaction.atomic():
        Node.objects.filter(pk=nodes[0].pk).update(x=value)


@pytest.mark.parametrize("field", ["focal_px", "cx", "cy", "row_time_us", "height_m", "exposure_us"])
def test_a_capture_camera_figure_that_is_not_finite_is_refused(client_for, users, testbed, field):
    from django.core.files.uploadedfile import SimpleUploadedFile

    body = {"frame": SimpleUploadedFile("f.png", b"x", content_type="image/png"), field: "Infinity"}
    response = client_for(users["operator"]).post("/api/v1/testbeds/lab-a/captures/", body, format="multipart")
    assert response.status_code == 400 and field in response.json()


@pytest.mark.parametrize("literal", NON_FINITE_JSON)
def test_the_robots_height_must_be_finite(client_for, users, testbed, literal):
    body = f'{{"base_url": "http://127.0.0.1:8081", "height_m": {literal}}}'
    response = post_json(client_for(users["manager"]), "/api/v1/testbeds/lab-a/robot/", body, method="put")
    assert response.status_code == 400 and "height_m" in response.json()
    assert not Robot.objects.exists()


def test_the_robots_drive_and_camera_commands_refuse_them(client_for, users, testbed):
    Robot.objects.create(testbed=testbed, base_url="http://127.0.0.1:9", height_m=1.2)
    client = client_for(users["operator"])
    drive = post_json(client, "/api/v1/testbeds/lab-a/robot/drive/", '{"direction": "forward", "speed": "nan"}')
    assert drive.status_code == 400 and "speed" in drive.json()
    camera = post_json(client, "/api/v1/testbeds/lab-a/robot/camera/", '{"gain": "NaN"}', method="put")
    assert camera.status_code == 400 and "gain" in camera.json()
