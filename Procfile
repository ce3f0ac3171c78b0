# The platform's processes (see README, "Processes"). Scale out by running more
# `worker` and `web` processes against the same REDIS_URL, DATABASE_URL and MQTT_URL.
web: python -m uvicorn vlp_site.asgi:application --host 0.0.0.0 --port ${PORT:-8000} --workers ${WEB_CONCURRENCY:-2} --lifespan off --no-proxy-headers
worker: celery -A vlp_site worker --pool=threads --concurrency=${WORKER_CONCURRENCY:-8} --loglevel=INFO
listener: python manage.py mqtt_listen
