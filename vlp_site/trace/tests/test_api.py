from vlp_site.trace.services import emit


def test_the_trace_lists_newest_first_and_only_your_testbeds(client_for, users, testbed, other_testbed):
    for i in range(3):
        emit(testbed, "test.event", f"event {i}")
    emit(other_testbed, "test.event", "elsewhere")
    body = client_for(users["viewer"]).get("/api/v1/trace/?testbed=lab-a").json()
    assert [e["message"] for e in body["results"]] == ["event 2", "event 1", "event 0"]
    assert client_for(users["viewer"]).get("/api/v1/trace/").json()["count"] == 3
    assert client_for(users["viewer"]).get("/api/v1/trace/?testbed=lab-b").json()["count"] == 0
    assert client_for(users["staff"]).get("/api/v1/trace/").json()["count"] == 4


def test_the_trace_filters_by_level_and_kind_prefix(client_for, users, testbed):
    emit(testbed, "node.added", "a")
    emit(testbed, "node.deleted", "b", level="warning")
    emit(testbed, "configuration.created", "c")
    client = client_for(users["viewer"])
    assert client.get("/api/v1/trace/?kind=node.").json()["count"] == 2
    assert [e["message"] for e in client.get("/api/v1/trace/?level=warning").json()["results"]] == ["b"]


def test_the_trace_is_paginated(client_for, users, testbed):
    for i in range(55):
        emit(testbed, "test.event", f"event {i}")
    body = client_for(users["viewer"]).get("/api/v1/trace/").json()
    assert body["count"] == 55 and len(body["results"]) == 50 and body["next"]
