"""Hostile requests answer 4xx, never 500: deep JSON, lone surrogates, NUL, unknown paths, huge bodies."""

import pytest
from asgiref.testing import ApplicationCommunicator
from rest_framework.test import APIClient

from nodes.models import Node

DEEP = "[" * 100_000 + "]" * 100_000


def post(client, url, body):
    return client.post(url, body, content_type="application/json")


@pytest.mark.parametrize("url", ["/api/v1/auth/token/", "/api/v1/nodes/", "/api/v1/configurations/"])
def test_json_nested_too_deep_is_a_parse_error(users, client_for, url):
    client = APIClient() if url.endswith("token/") else client_for(users["staff"])
    response = post(client, url, DEEP)
    assert response.status_code == 400 and "nested too deeply" in response.json()["detail"]


@pytest.mark.parametrize(
    ("url", "body"),
    [
        ("/api/v1/configurations/", '{"testbed": "\\ud800", "modulation": "pwm", "nodes": []}'),
        ("/api/v1/configurations/", '{"testbed": "lab-a", "modulation": "pwm", "nodes": ["\\udfff"]}'),
        ("/api/v1/nodes/", '{"dev_eui": "70b3d57ed0000099", "name": "\\ud800", "testbed": "lab-a"}'),
        ("/api/v1/auth/token/", '{"username": "\\ud800", "password": "x"}'),
    ],
)
def test_a_lone_surrogate_is_a_parse_error(users, client_for, url, body):
    response = post(client_for(users["staff"]), url, body)
    assert response.status_code == 400 and "surrogate" in response.json()["detail"]


def test_a_valid_surrogate_pair_is_text_like_any_other(users, client_for, testbed):
    body = '{"dev_eui": "70b3d57ed0000099", "name": "lamp \\ud83d\\udca1", "testbed": "lab-a"}'
    assert post(client_for(users["staff"]), "/api/v1/nodes/", body).status_code == 201
    assert Node.objects.get().name == "lamp 💡"


@pytest.mark.parametrize(
    ("url", "body"),
    [
        ("/api/v1/configurations/", '{"testbed": "lab-\\u0000", "modulation": "pwm", "nodes": ["70b3d57ed0000001"]}'),
        ("/api/v1/testbeds/", '{"name": "a\\u0000b", "slug": "a\\u0000b"}'),
        ("/api/v1/testbeds/lab-a/members/", '{"username": "a\\u0000", "role": "viewer"}'),
        ("/api/v1/nodes/", '{"dev_eui": "70b3d57ed0000099", "name": "n\\u0000", "testbed": "lab-a"}'),
    ],
)
def test_nul_in_text_is_a_field_error(users, client_for, nodes, url, body):
    response = post(client_for(users["staff"]), url, body)
    assert response.status_code == 400, response.content


@pytest.mark.parametrize(
    "url",
    ["/api/v1/nowhere/", "/api/v1/testbeds/lab-a/members/a%00b/", "/api/v1/nodes/zz/", "/api/v1/"],
)
def test_an_unmatched_api_path_answers_a_json_404(users, client_for, testbed, url):
    for client in (client_for(users["staff"]), APIClient()):
        response = client.get(url)
        assert response.status_code == 404 and response["Content-Type"] == "application/json", url
        assert "detail" in response.json()


@pytest.mark.parametrize(
    "url",
    [
        "/api/v1/nodes/?enabled=maybe",
        "/api/v1/configurations/?state=bogus",
        "/api/v1/configurations/?created_after=yesterday",
        "/api/v1/trace/?since=notadate",
        "/api/v1/trace/?level=loud",
    ],
)
def test_an_invalid_filter_value_is_a_400(users, client_for, url):
    assert client_for(users["staff"]).get(url).status_code == 400


def test_the_boolean_filter_still_filters(users, client_for, nodes):
    Node.objects.filter(pk=nodes[0].pk).update(enabled=False)
    client = client_for(users["viewer"])
    assert [n["name"] for n in client.get("/api/v1/nodes/?enabled=false").json()["results"]] == ["node-1"]
    assert client.get("/api/v1/nodes/?enabled=true").json()["count"] == 2


@pytest.mark.parametrize(
    "spelling", ["70-B3-D5-7E-D0-00-00-02", "70:b3:d5:7e:d0:00:00:02", "7ED0000002", "0x70B3D57ED0"]
)
def test_search_finds_a_dev_eui_in_any_spelling(users, client_for, nodes, spelling):
    found = client_for(users["viewer"]).get("/api/v1/nodes/", {"search": spelling}).json()["results"]
    assert "node-2" in [n["name"] for n in found]
    if len(spelling) > 12:
        assert [n["name"] for n in found] == ["node-2"]


def test_search_by_name_still_works(users, client_for, nodes):
    found = client_for(users["viewer"]).get("/api/v1/nodes/?search=NODE-3").json()["results"]
    assert [n["name"] for n in found] == ["node-3"]


# --- request bodies: limited before Django reads them (ASGI)


async def _asgi_post(body_chunks, headers):
    from vlp_site.asgi import application

    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": "POST",
        "scheme": "http",
        "path": "/api/v1/auth/token/",
        "raw_path": b"/api/v1/auth/token/",
        "query_string": b"",
        "headers": [(b"host", b"127.0.0.1"), *headers],
        "client": ("127.0.0.1", 5000),
        "server": ("127.0.0.1", 8000),
    }
    app = ApplicationCommunicator(application, scope)
    for index, chunk in enumerate(body_chunks):
        await app.send_input({"type": "http.request", "body": chunk, "more_body": index < len(body_chunks) - 1})
    start = await app.receive_output(timeout=10)
    body = await app.receive_output(timeout=10)
    return start["status"], body["body"]


async def test_a_declared_body_over_the_limit_is_refused_unread(settings):
    settings.REQUEST_BODY_MAX_BYTES = 2048
    headers = [(b"content-type", b"application/json"), (b"content-length", b"300000000")]
    status, body = await _asgi_post([b"{}"], headers)
    assert status == 413 and b"2048 bytes" in body


async def test_a_streamed_body_is_refused_once_it_passes_the_limit(settings):
    settings.REQUEST_BODY_MAX_BYTES = 2048
    status, _ = await _asgi_post([b" " * 1024] * 4, [(b"content-type", b"application/json")])
    assert status == 413


async def test_an_upload_has_the_larger_limit(settings):
    settings.REQUEST_BODY_MAX_BYTES = 2048
    settings.REQUEST_UPLOAD_MAX_BYTES = 10_000
    small_upload = [(b"content-type", b"multipart/form-data; boundary=x"), (b"content-length", b"5000")]
    assert (await _asgi_post([b"-" * 5000], small_upload))[0] != 413
    big_upload = [(b"content-type", b"multipart/form-data; boundary=x"), (b"content-length", b"20000")]
    assert (await _asgi_post([b"-" * 10], big_upload))[0] == 413
