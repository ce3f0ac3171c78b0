# VLP testbed platform. `make help` lists the targets.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
HOST ?= 127.0.0.1
PORT ?= 8000

.DEFAULT_GOAL := help
.PHONY: help venv install install-dev run migrate demo serve test test-python test-firmware lint bench screenshots clean

help: ## Show this help, and the database the targets use
	@grep -hE '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk -F':.*?## ' '{printf "  \033[36m%-14s\033[0m %s\n", $$1, $$2}'
	@echo
	@if [ -n "$$DATABASE_URL" ]; then \
		echo "Database: $$(printf '%s' "$$DATABASE_URL" | sed -E 's#(://[^:/@]*):[^@]*@#\1:***@#')  (from DATABASE_URL)"; \
	else \
		echo "Database: SQLite, $${VLP_DATA_DIR:-var}/vlp.sqlite3  (set DATABASE_URL=postgres://user:password@host/name for PostgreSQL)"; \
	fi

$(VENV)/.installed: requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	touch $@

$(VENV)/.installed-dev: requirements-dev.txt $(VENV)/.installed
	$(PY) -m pip install --quiet -r requirements-dev.txt
	touch $@

install: $(VENV)/.installed ## Create .venv and install the runtime requirements

install-dev: $(VENV)/.installed-dev ## Also install the test and lint tools

migrate: install ## Apply database migrations
	$(PY) manage.py migrate --noinput

demo: migrate ## Create the demo testbed and print the demo login
	$(PY) manage.py seed_demo

run: demo ## Run the whole platform (web, worker, listener, embedded brokers, virtual network server)
	@if [ "$(HOST)" = "0.0.0.0" ]; then \
		echo "From the LAN: http://$$(hostname -I 2>/dev/null | cut -d' ' -f1):$(PORT)/ once that address is in ALLOWED_HOSTS (now: $${ALLOWED_HOSTS:-127.0.0.1,localhost,[::1]}; README, Set-up)"; \
	fi
	$(PY) manage.py run_platform --host $(HOST) --port $(PORT)

test: lint test-python test-firmware ## Run every test: lint, Python (on $$DATABASE_URL or SQLite), then the firmware checks

test-python: install-dev ## Run the Python test suite
	$(PY) -m pytest

test-firmware: ## Host tests, sweep, fuzzing and cross-build of the node firmware
	@if [ -f firmware/Makefile ]; then $(MAKE) -C firmware check PYTHON=$(abspath $(PY)); else echo "firmware/ not present yet"; fi

lint: install-dev ## Check style with ruff
	$(VENV)/bin/ruff check .

screenshots: install-dev ## Drive Chromium through every portal page; PNGs into docs/screenshots/
	$(PY) docs/screenshots.py

bench: install-dev ## Run the benchmarks under bench/ (JSON on stdout)
	@if [ -f bench/api_bench.py ]; then $(PY) bench/api_bench.py; fi
	$(PY) bench/delivery_bench.py
	$(PY) bench/detection_bench.py

clean: ## Remove the virtual environment, the local database and build output
	rm -rf $(VENV) var firmware/build

.PHONY: real-frames
real-frames: ## Fetch the real phone frames the real-frame tests read into $VLP_REAL_FRAMES (GIT_DIR=a local clone of lab11/vlc-localization)
	@test -n "$$VLP_REAL_FRAMES" || { echo "set VLP_REAL_FRAMES to the folder the frames go to"; exit 2; }
	$(PY) detection/tools/fetch_real_frames.py $(if $(GIT_DIR),--git-dir $(GIT_DIR))
