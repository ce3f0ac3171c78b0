from nodes.models import Node


def test_a_page_holds_up_to_1000_rows(manager_client, testbed):
    Node.objects.bulk_create(Node(testbed=testbed, name=f"n{i:04}", dev_eui=f"{i:016x}") for i in range(1005))
    assert len(manager_client.get("/api/v1/nodes/?page_size=1000").json()["results"]) == 1000
    assert len(manager_client.get("/api/v1/nodes/?page_size=5000").json()["results"]) == 1000
