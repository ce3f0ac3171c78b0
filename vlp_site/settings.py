"""Django settings, read from the environment (see README, "Production settings").

With no variables set the platform runs on embedded defaults: SQLite under
``var/``, the in-memory channel layer, DEBUG off, a development secret key
generated once into ``var/``. Each variable switches one part to its production
counterpart.
"""

from __future__ import annotations

import ipaddress
import secrets
from pathlib import Path

import dj_database_url
from django.core.exceptions import ImproperlyConfigured

from vlp_site.env import env_bool, env_choice, env_float, env_int, env_list, env_str, env_url

BASE_DIR = Path(__file__).resolve().parent.parent
DATA_DIR = Path(env_str("VLP_DATA_DIR", str(BASE_DIR / "var")))

DEBUG = env_bool("DEBUG", False)
ALLOWED_HOSTS = env_list("ALLOWED_HOSTS", ["127.0.0.1", "localhost", "[::1]"])
CSRF_TRUSTED_ORIGINS = env_list("CSRF_TRUSTED_ORIGINS", [])
# Served over HTTPS only (directly, or by a proxy named in TRUSTED_PROXIES): cookies are
# sent over HTTPS only, plain HTTP is redirected, and browsers are told to keep to HTTPS
# (HSTS, for an hour by default: long enough to matter, short enough to undo a mistake).
HTTPS = env_bool("HTTPS", False)
SESSION_COOKIE_SECURE = CSRF_COOKIE_SECURE = SECURE_SSL_REDIRECT = HTTPS
SECURE_HSTS_SECONDS = env_int("SECURE_HSTS_SECONDS", 3600 if HTTPS else 0, minimum=0)
# Only where every subdomain is HTTPS too, and for the browsers' preload list: the deployer's choice.
SECURE_HSTS_INCLUDE_SUBDOMAINS = env_bool("SECURE_HSTS_INCLUDE_SUBDOMAINS", False)
SECURE_HSTS_PRELOAD = env_bool("SECURE_HSTS_PRELOAD", False)


def _secret_key() -> str:
    """SECRET_KEY from the environment, else a development key kept in DATA_DIR.

    Keeping the generated key on disk lets sessions survive a restart of
    ``make run``; a production deployment sets SECRET_KEY and never uses it.
    """
    key = env_str("SECRET_KEY")
    if key:
        if len(key) < 32:
            raise ImproperlyConfigured("SECRET_KEY must be at least 32 characters long")
        return key
    path = DATA_DIR / "dev-secret-key"
    try:
        return path.read_text().strip()
    except FileNotFoundError:
        DATA_DIR.mkdir(parents=True, exist_ok=True)
        key = secrets.token_urlsafe(50)
        path.write_text(key)
        path.chmod(0o600)
        return key


SECRET_KEY = _secret_key()

INSTALLED_APPS = [
    "django.contrib.admin",
    "django.contrib.auth",
    "django.contrib.contenttypes",
    "django.contrib.sessions",
    "django.contrib.messages",
    "django.contrib.staticfiles",
    "rest_framework",
    "rest_framework.authtoken",
    "django_filters",
    "drf_spectacular",
    "drf_spectacular_sidecar",
    "channels",
    "vlp_site.trace",
    "nodes",
    "configs",
    "detection",
    "django_htmx",
    "portal",
]

MIDDLEWARE = [
    "django.middleware.security.SecurityMiddleware",
    "whitenoise.middleware.WhiteNoiseMiddleware",
    "django.contrib.sessions.middleware.SessionMiddleware",
    "django.middleware.common.CommonMiddleware",
    "django.middleware.csrf.CsrfViewMiddleware",
    "django.contrib.auth.middleware.AuthenticationMiddleware",
    "django.contrib.messages.middleware.MessageMiddleware",
    "django.middleware.clickjacking.XFrameOptionsMiddleware",
    "django_htmx.middleware.HtmxMiddleware",
]

ROOT_URLCONF = "vlp_site.urls"
ASGI_APPLICATION = "vlp_site.asgi.application"

TEMPLATES = [
    {
        "BACKEND": "django.template.backends.django.DjangoTemplates",
        "DIRS": [],
        "APP_DIRS": True,
        "OPTIONS": {
            "context_processors": [
                "django.template.context_processors.request",
                "django.contrib.auth.context_processors.auth",
                "django.contrib.messages.context_processors.messages",
                "portal.context_processors.navigation",
            ],
        },
    },
]

# --- Database: SQLite under DATA_DIR unless DATABASE_URL names PostgreSQL.
DATABASE_URL = env_url("DATABASE_URL", schemes=("postgres", "postgresql", "sqlite"))
if DATABASE_URL:
    # A connection pool per process (0 turns it off): under ASGI each request runs in a
    # worker thread, where persistent connections would not be reused.
    DB_POOL_SIZE = env_int("DB_POOL_SIZE", 8, minimum=0, maximum=200)
    DATABASES = {
        "default": dj_database_url.parse(
            DATABASE_URL, conn_max_age=0 if DB_POOL_SIZE else env_int("DB_CONN_MAX_AGE", 60, minimum=0)
        )
    }
    if DATABASES["default"]["ENGINE"] == "django.db.backends.postgresql":
        options = DATABASES["default"].setdefault("OPTIONS", {})
        # Send parameters apart from the SQL: no client-side quoting of every
        # value, which dominates bulk inserts of node configurations.
        options["server_side_binding"] = True
        # Our pool is in-process (no PgBouncer in between), so prepared statements are
        # safe: a statement run twice on a connection is planned once, not every time.
        # 0 turns them off (behind PgBouncer in transaction mode, say).
        options.setdefault("prepare_threshold", env_int("DB_PREPARE_THRESHOLD", 2, minimum=0) or None)
        if DB_POOL_SIZE:
            options["pool"] = {"min_size": 1, "max_size": DB_POOL_SIZE, "timeout": 10}
else:
    DATA_DIR.mkdir(parents=True, exist_ok=True)
    DATABASES = {
        "default": {
            "ENGINE": "django.db.backends.sqlite3",
            "NAME": DATA_DIR / "vlp.sqlite3",
            # Several processes (web, worker, listener) share the file: wait for locks.
            "OPTIONS": {"timeout": 20, "transaction_mode": "IMMEDIATE"},
        }
    }
DEFAULT_AUTO_FIELD = "django.db.models.BigAutoField"

# --- Redis: the Channels layer, the cache and Celery when set.
REDIS_URL = env_url("REDIS_URL", schemes=("redis", "rediss", "unix"))
if REDIS_URL:
    CHANNEL_LAYERS = {"default": {"BACKEND": "channels_redis.core.RedisChannelLayer", "CONFIG": {"hosts": [REDIS_URL]}}}
    CACHES = {"default": {"BACKEND": "django.core.cache.backends.redis.RedisCache", "LOCATION": REDIS_URL}}
else:
    CHANNEL_LAYERS = {"default": {"BACKEND": "channels.layers.InMemoryChannelLayer"}}
    CACHES = {"default": {"BACKEND": "django.core.cache.backends.locmem.LocMemCache"}}
# State that several processes share (the listener's broker connection, read by the web):
# Redis when set, else files under DATA_DIR (one machine, the embedded setup).
CACHES["shared"] = (
    {"BACKEND": "django.core.cache.backends.redis.RedisCache", "LOCATION": REDIS_URL, "KEY_PREFIX": "vlp-shared"}
    if REDIS_URL
    else {"BACKEND": "django.core.cache.backends.filebased.FileBasedCache", "LOCATION": DATA_DIR / "shared-cache"}
)

# --- Celery (worker): Redis as broker and result backend when REDIS_URL is set. Without it the
# broker is in-process memory, enough for tests and single commands; `manage.py run_platform`
# starts an embedded Redis and hands REDIS_URL to every process it starts.
CELERY_BROKER_URL = REDIS_URL or "memory://"
CELERY_RESULT_BACKEND = REDIS_URL or None
# One backend object for the process: Celery otherwise builds one per thread — an
# entry-point scan of every installed package — and Django's ASGI handler runs each
# request in a new thread, so every request that enqueued a task paid for it (~5 ms).
CELERY_RESULT_BACKEND_THREAD_SAFE = True
CELERY_TASK_IGNORE_RESULT = True
# Early acks. A task lost with its worker leaves its row queued, and the listener's sweep
# (DELIVERY_SWEEP_GRACE_S) enqueues it again. Late acks, sent from the thread pool, were
# sometimes never recorded under load; once a worker holds as many unacknowledged
# messages as its prefetch count, it stops consuming for good (seen in the broker-fault
# test: 5 unacked, 160 waiting, the worker idle).
CELERY_TASK_ACKS_LATE = False
CELERY_WORKER_PREFETCH_MULTIPLIER = 1
CELERY_BROKER_CONNECTION_RETRY_ON_STARTUP = True
CELERY_TASK_DEFAULT_QUEUE = env_str("CELERY_QUEUE", "vlp")
# Paced downlinks wait in the worker until their send time, up to hours for a large EU868
# configuration: Redis must not hand them to another worker meanwhile. A task lost with its
# worker is found again by the listener's sweep (DELIVERY_SWEEP_GRACE_S), not by this timeout.
CELERY_BROKER_TRANSPORT_OPTIONS = {"visibility_timeout": env_int("CELERY_VISIBILITY_TIMEOUT_S", 12 * 3600, minimum=60)}
CELERY_TIMEZONE = "UTC"

# --- MQTT broker: every process keeps one connection to it (see README, "Processes").
EMBEDDED_MQTT_PORT = env_int("EMBEDDED_MQTT_PORT", 11883, minimum=1, maximum=65535)
EMBEDDED_REDIS_PORT = env_int("EMBEDDED_REDIS_PORT", 16379, minimum=1, maximum=65535)
MQTT_URL = env_url("MQTT_URL", f"mqtt://127.0.0.1:{EMBEDDED_MQTT_PORT}", schemes=("mqtt", "mqtts"))
MQTT_KEEPALIVE_S = env_int("MQTT_KEEPALIVE_S", 30, minimum=5, maximum=3600)
MQTT_RECONNECT_MAX_S = env_float("MQTT_RECONNECT_MAX_S", 4.0, minimum=0.1)
MQTT_PUBLISH_TIMEOUT_S = env_float("MQTT_PUBLISH_TIMEOUT_S", 5.0, minimum=0.1)
# The listener's client id: its broker session (and the events queued in it while the listener
# restarts) belongs to this id. Give each listener its own when you run several.
MQTT_LISTENER_CLIENT_ID = env_str("MQTT_LISTENER_CLIENT_ID", "")
# With several listeners, a shared subscription group splits the events among them.
MQTT_LISTENER_SHARE_GROUP = env_str("MQTT_LISTENER_SHARE_GROUP", "")
# The MQTT test console may only subscribe and publish below this prefix. {application_id}
# and {testbed} are replaced; empty means the network server's topics of the testbed's application.
MQTT_CONSOLE_PREFIX = env_str("MQTT_CONSOLE_PREFIX", "")

# --- Network server: chirpstack (v4), tts (The Things Stack v3) or virtual (simulator/network_server).
NETWORK_SERVER = env_choice("NETWORK_SERVER", "virtual", ("chirpstack", "tts", "virtual"))
CHIRPSTACK_API_URL = env_str("CHIRPSTACK_API_URL", "")  # host:port of the gRPC API, e.g. chirpstack:8080
CHIRPSTACK_API_TOKEN = env_str("CHIRPSTACK_API_TOKEN", "")
CHIRPSTACK_API_TLS = env_bool("CHIRPSTACK_API_TLS", False)
CHIRPSTACK_DEVICE_PROFILE_ID = env_str("CHIRPSTACK_DEVICE_PROFILE_ID", "")
TTS_API_URL = env_url("TTS_API_URL", "", schemes=("http", "https"))
TTS_API_KEY = env_str("TTS_API_KEY", "")
TTS_FREQUENCY_PLAN_ID = env_str("TTS_FREQUENCY_PLAN_ID", "EU_863_870_TTN")
TTS_LORAWAN_VERSION = env_str("TTS_LORAWAN_VERSION", "MAC_V1_0_3")
TTS_LORAWAN_PHY_VERSION = env_str("TTS_LORAWAN_PHY_VERSION", "PHY_V1_0_3_REV_A")
TTS_DEVICE_ID_PREFIX = env_str("TTS_DEVICE_ID_PREFIX", "eui-")
NETWORK_SERVER_TIMEOUT_S = env_float("NETWORK_SERVER_TIMEOUT_S", 10.0, minimum=0.1)
if NETWORK_SERVER == "chirpstack" and not (CHIRPSTACK_API_URL and CHIRPSTACK_API_TOKEN):
    raise ImproperlyConfigured("NETWORK_SERVER=chirpstack needs CHIRPSTACK_API_URL and CHIRPSTACK_API_TOKEN")
if NETWORK_SERVER == "tts" and not (TTS_API_URL and TTS_API_KEY):
    raise ImproperlyConfigured("NETWORK_SERVER=tts needs TTS_API_URL and TTS_API_KEY")
if NETWORK_SERVER == "tts" and MQTT_LISTENER_SHARE_GROUP:
    # TTS's MQTT server refuses $share/… subscriptions (and keeps no session for a client).
    raise ImproperlyConfigured(
        "MQTT_LISTENER_SHARE_GROUP cannot be used with NETWORK_SERVER=tts: The Things Stack's MQTT server "
        "refuses shared subscriptions; run one listener"
    )

# --- Robots: the server connects to a robot's address, so only these origins
# (scheme://host:port) may be one; the default is the virtual robot of `make run`.
ROBOT_ALLOWED_ORIGINS = env_list("ROBOT_ALLOWED_ORIGINS", ["http://127.0.0.1:8081", "http://localhost:8081"])

# --- Delivery of configurations (configs.delivery) and the listener's watchdogs.
DELIVERY_MAX_ATTEMPTS = env_int("DELIVERY_MAX_ATTEMPTS", 8, minimum=1, maximum=100)
DELIVERY_RETRY_BACKOFF_S = env_float("DELIVERY_RETRY_BACKOFF_S", 1.0, minimum=0.01)
DELIVERY_RETRY_BACKOFF_MAX_S = env_float("DELIVERY_RETRY_BACKOFF_MAX_S", 60.0, minimum=0.01)
DELIVERY_SEND_TIMEOUT_S = env_float("DELIVERY_SEND_TIMEOUT_S", 300.0, minimum=1.0)
DELIVERY_REPORT_TIMEOUT_S = env_float("DELIVERY_REPORT_TIMEOUT_S", 120.0, minimum=1.0)
DELIVERY_SWEEP_GRACE_S = env_float("DELIVERY_SWEEP_GRACE_S", 30.0, minimum=1.0)
# Added to the duty-cycle spacing of consecutive downlinks of one gateway.
PACING_GUARD_MS = env_float("PACING_GUARD_MS", 50.0, minimum=0.0)
LISTENER_TICK_S = env_float("LISTENER_TICK_S", 1.0, minimum=0.05)
# After the broker lost the listener's session, how long late events may still come
# before the rows that had one on its way are published again (configs.delivery).
# Shorter than the delivery timeouts, or the rows would fail before they are published again.
LISTENER_SESSION_LOSS_GRACE_S = env_float(
    "LISTENER_SESSION_LOSS_GRACE_S", min(10.0, DELIVERY_SEND_TIMEOUT_S / 2, DELIVERY_REPORT_TIMEOUT_S / 2), minimum=0.0
)

# --- Request bodies (vlp_site.body_limit): larger ones are answered 413 before they are read.
REQUEST_BODY_MAX_BYTES = env_int("REQUEST_BODY_MAX_BYTES", 1024 * 1024, minimum=1024)  # JSON and forms
REQUEST_UPLOAD_MAX_BYTES = env_int("REQUEST_UPLOAD_MAX_BYTES", 65 * 1024 * 1024, minimum=1024)  # a frame and its fields
DATA_UPLOAD_MAX_MEMORY_SIZE = REQUEST_BODY_MAX_BYTES  # Django's own check, for forms and request.body

# --- Sign-in limits (vlp_site.login_throttle): failed password sign-ins counted over a window.
AUTHENTICATION_BACKENDS = ["vlp_site.login_throttle.ThrottledModelBackend"]
LOGIN_FAILURE_WINDOW_S = env_float("LOGIN_FAILURE_WINDOW_S", 900.0, minimum=1.0)
LOGIN_FAILURES_PER_ACCOUNT = env_int("LOGIN_FAILURES_PER_ACCOUNT", 10, minimum=1)
LOGIN_FAILURES_PER_CLIENT = env_int("LOGIN_FAILURES_PER_CLIENT", 30, minimum=1)
# Addresses or networks of the reverse proxies in front of the web process. Only a request
# from one of them has its X-Forwarded-For (client address) and X-Forwarded-Proto read.
TRUSTED_PROXIES = env_list("TRUSTED_PROXIES", [])
for _proxy in TRUSTED_PROXIES:
    try:
        ipaddress.ip_network(_proxy, strict=False)
    except ValueError:
        raise ImproperlyConfigured(f"TRUSTED_PROXIES: {_proxy!r} is not an IP address or network") from None
if TRUSTED_PROXIES:
    # The proxy terminates TLS and says so; from anyone else the header means nothing.
    SECURE_PROXY_SSL_HEADER = ("HTTP_X_FORWARDED_PROTO", "https")

AUTH_PASSWORD_VALIDATORS = [
    {"NAME": "django.contrib.auth.password_validation.UserAttributeSimilarityValidator"},
    {"NAME": "django.contrib.auth.password_validation.MinimumLengthValidator"},
    {"NAME": "django.contrib.auth.password_validation.CommonPasswordValidator"},
    {"NAME": "django.contrib.auth.password_validation.NumericPasswordValidator"},
]

LANGUAGE_CODE = "en-us"
TIME_ZONE = env_str("TIME_ZONE", "UTC")
USE_I18N = True
USE_TZ = True

STATIC_URL = "static/"
STATIC_ROOT = DATA_DIR / "static"
STATIC_ROOT.mkdir(parents=True, exist_ok=True)  # WhiteNoise expects it even before collectstatic
MEDIA_URL = "media/"
MEDIA_ROOT = Path(env_str("MEDIA_ROOT", str(DATA_DIR / "media")))
STORAGES = {
    "default": {"BACKEND": "django.core.files.storage.FileSystemStorage"},
    "staticfiles": {"BACKEND": "whitenoise.storage.CompressedStaticFilesStorage"},
}
# Serve admin and API-docs assets straight from the apps when collectstatic has not run.
WHITENOISE_USE_FINDERS = True

LOGIN_URL = "/accounts/login/"
LOGIN_REDIRECT_URL = "/"
LOGOUT_REDIRECT_URL = "/"

# --- REST API
REST_FRAMEWORK = {
    "DEFAULT_AUTHENTICATION_CLASSES": [
        "vlp_site.authentication.ExpiringTokenAuthentication",
        "rest_framework.authentication.SessionAuthentication",
    ],
    "DEFAULT_PERMISSION_CLASSES": ["rest_framework.permissions.IsAuthenticated"],
    "DEFAULT_PAGINATION_CLASS": "vlp_site.pagination.StandardPagination",
    "DEFAULT_FILTER_BACKENDS": [
        "django_filters.rest_framework.DjangoFilterBackend",
        "rest_framework.filters.SearchFilter",
        "rest_framework.filters.OrderingFilter",
    ],
    "DEFAULT_SCHEMA_CLASS": "drf_spectacular.openapi.AutoSchema",
    "DEFAULT_PARSER_CLASSES": [
        "vlp_site.parsers.JSONParser",
        "rest_framework.parsers.FormParser",
        "rest_framework.parsers.MultiPartParser",
    ],
    "DEFAULT_THROTTLE_RATES": {"auth": env_str("AUTH_THROTTLE_RATE", "20/min")},
    # Throttles see the connection's address, never a client's X-Forwarded-For
    # (vlp_site.client_address reads it from TRUSTED_PROXIES only).
    "NUM_PROXIES": 0,
    "EXCEPTION_HANDLER": "vlp_site.api.exception_handler",
    "TEST_REQUEST_DEFAULT_FORMAT": "json",
}
SPECTACULAR_SETTINGS = {
    "TITLE": "VLP testbed platform API",
    "DESCRIPTION": "Node inventory, light configurations and the system trace of Visible Light Positioning testbeds.",
    "VERSION": "1",
    "SERVE_INCLUDE_SCHEMA": False,
    "SWAGGER_UI_DIST": "SIDECAR",
    "SWAGGER_UI_FAVICON_HREF": "SIDECAR",
    "REDOC_DIST": "SIDECAR",
    "COMPONENT_SPLIT_REQUEST": True,
}

# API tokens (POST /api/v1/auth/token/) are refused and deleted this long after they were issued.
API_TOKEN_TTL_S = env_int("API_TOKEN_TTL_S", 30 * 24 * 3600, minimum=60)

# How many persisted events a WebSocket client receives when it connects.
TRACE_BACKLOG = env_int("TRACE_BACKLOG", 50, minimum=0, maximum=1000)

LOGGING = {
    "version": 1,
    "disable_existing_loggers": False,
    "formatters": {"plain": {"format": "%(asctime)s %(levelname)s %(name)s: %(message)s"}},
    # No API token in a log line (``?token=`` of old WebSocket clients); the ASGI server's
    # own loggers get the same filter from vlp_site.asgi.
    "filters": {"redact_tokens": {"()": "vlp_site.log_redaction.RedactTokens"}},
    "handlers": {"console": {"class": "logging.StreamHandler", "formatter": "plain", "filters": ["redact_tokens"]}},
    "root": {"handlers": ["console"], "level": env_str("LOG_LEVEL", "INFO")},
}
