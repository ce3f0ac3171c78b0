import os
import subprocess
import sys
from pathlib import Path

import pytest
from django.core.exceptions import ImproperlyConfigured

from vlp_site.env import env_bool, env_choice, env_int, env_list, env_str, env_url

ROOT = Path(__file__).resolve().parents[2]


def test_unset_or_blank_variables_give_the_default():
    assert env_str("X", "d", environ={}) == "d"
    assert env_int("X", 5, environ={"X": "  "}) == 5
    assert env_bool("X", True, environ={}) is True
    assert env_list("X", ["a"], environ={}) == ["a"]


@pytest.mark.parametrize(("raw", "value"), [("1", True), ("TRUE", True), ("on", True), ("0", False), ("no", False)])
def test_booleans_are_read_in_their_usual_spellings(raw, value):
    assert env_bool("DEBUG", environ={"DEBUG": raw}) is value


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: env_bool("DEBUG", environ={"DEBUG": "maybe"}), "DEBUG must be a boolean"),
        (lambda: env_int("N", 1, environ={"N": "ten"}), "N must be an integer"),
        (lambda: env_int("N", 1, minimum=0, environ={"N": "-1"}), "N must be at least 0"),
        (lambda: env_int("N", 1, maximum=9, environ={"N": "10"}), "N must be at most 9"),
        (lambda: env_choice("NS", "a", ("a", "b"), environ={"NS": "c"}), "NS must be one of a, b"),
        (
            lambda: env_url("DATABASE_URL", schemes=("postgres",), environ={"DATABASE_URL": "mysql://x/y"}),
            "postgres://",
        ),
        (lambda: env_url("REDIS_URL", schemes=("redis",), environ={"REDIS_URL": "redis://h:port/0"}), "invalid port"),
        (lambda: env_url("REDIS_URL", schemes=("redis",), environ={"REDIS_URL": "redis:///0"}), "must name a host"),
    ],
)
def test_a_bad_value_is_refused_naming_the_variable(call, message):
    with pytest.raises(ImproperlyConfigured, match=message):
        call()


def test_lists_are_comma_separated_without_blanks():
    assert env_list("H", [], environ={"H": "a.example, b.example,,"}) == ["a.example", "b.example"]


def _settings_in_subprocess(**env):
    code = (
        "import django, json; django.setup(); from django.conf import settings as s; "
        "print(json.dumps([s.DATABASES['default']['ENGINE'], s.CHANNEL_LAYERS['default']['BACKEND'], s.DEBUG]))"
    )
    environ = {k: v for k, v in os.environ.items() if k not in ("DATABASE_URL", "REDIS_URL", "DEBUG")}
    environ.update(DJANGO_SETTINGS_MODULE="vlp_site.settings", **env)
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=environ, capture_output=True, text=True)


def test_the_defaults_are_sqlite_the_in_memory_layer_and_debug_off(tmp_path):
    result = _settings_in_subprocess(VLP_DATA_DIR=str(tmp_path))
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == '["django.db.backends.sqlite3", "channels.layers.InMemoryChannelLayer", false]'
    assert (tmp_path / "dev-secret-key").exists()


def test_database_url_and_redis_url_switch_to_postgresql_and_redis(tmp_path):
    result = _settings_in_subprocess(
        VLP_DATA_DIR=str(tmp_path), DATABASE_URL="postgres://u@127.0.0.1:5432/vlp", REDIS_URL="redis://127.0.0.1:6379/0"
    )
    assert result.returncode == 0, result.stderr
    assert "postgresql" in result.stdout and "channels_redis" in result.stdout


def test_a_malformed_setting_stops_the_platform_at_start_up(tmp_path):
    result = _settings_in_subprocess(VLP_DATA_DIR=str(tmp_path), DATABASE_URL="mongodb://x/y")
    assert result.returncode != 0 and "ImproperlyConfigured" in result.stderr and "DATABASE_URL" in result.stderr


def test_a_short_secret_key_is_refused(tmp_path):
    result = _settings_in_subprocess(VLP_DATA_DIR=str(tmp_path), SECRET_KEY="short")
    assert result.returncode != 0 and "SECRET_KEY" in result.stderr


def test_an_https_deployment_passes_djangos_deploy_checks():
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    import secrets

    env = {
        **os.environ,
        "HTTPS": "true",
        "SECURE_HSTS_INCLUDE_SUBDOMAINS": "true",
        "SECURE_HSTS_PRELOAD": "true",
        "SECRET_KEY": secrets.token_urlsafe(50),
        "DEBUG": "false",
    }
    env.pop("DATABASE_URL", None)
    check = subprocess.run(
        [sys.executable, "manage.py", "check", "--deploy", "--fail-level", "WARNING"],
        cwd=root, env=env, capture_output=True, text=True, timeout=120,
    )
    assert check.returncode == 0, check.stdout + check.stderr


def test_a_share_group_with_the_things_stack_is_refused_at_start_up(tmp_path):
    result = _settings_in_subprocess(
        VLP_DATA_DIR=str(tmp_path),
        NETWORK_SERVER="tts",
        TTS_API_URL="https://eu1.cloud.thethings.network",
        TTS_API_KEY="NNSXS.key",
        MQTT_LISTENER_SHARE_GROUP="vlp",
    )
    assert result.returncode != 0 and "refuses shared subscriptions" in result.stderr
