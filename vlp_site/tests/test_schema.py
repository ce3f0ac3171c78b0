from django.core.management import call_command


def test_the_openapi_schema_generates_without_a_warning(tmp_path):
    out = tmp_path / "schema.yml"
    call_command("spectacular", "--validate", "--fail-on-warn", "--file", str(out))
    text = out.read_text()
    for path in ("/api/v1/nodes/{dev_eui}/", "/api/v1/configurations/", "/api/v1/trace/", "/api/v1/auth/token/"):
        assert path in text
