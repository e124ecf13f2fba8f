# FieldAnt: `make run` serves the app, `make test` checks everything.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint typecheck bench install browser postgres clean lock

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# The service on :8000 and a simulated rover (10x clock) on MAVLink UDP 14540 beside it.
run: $(STAMP)
	$(BIN)/fieldant sim-rover --url udpout://127.0.0.1:14540 --speedup 10 \
	    --truth-map planner/maps/farm.txt > data-sim-rover.log 2>&1 & sim=$$!; \
	trap 'kill $$sim 2>/dev/null' EXIT INT TERM; \
	FIELDANT_ROVER_URL=udpin://127.0.0.1:14540 $(BIN)/fieldant serve --host 127.0.0.1 --port 8000

lint: $(STAMP)
	$(BIN)/ruff check app planner tests migrations

typecheck: $(STAMP)
	$(BIN)/mypy app planner

# The browser tests drive Debian's headless Chromium (Playwright never downloads one here).
browser:
	@command -v chromium-headless-shell >/dev/null || command -v chromium >/dev/null || \
	    { apt-get update -qq && apt-get install -y -qq chromium-headless-shell fonts-liberation; }

# The API tests run a second time on PostgreSQL (a throwaway server: tests/pg.py).
postgres:
	@command -v initdb >/dev/null || ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1 || \
	    { apt-get update -qq && apt-get install -y -qq postgresql; }

# Two workers, each module in one of them (its module-scoped servers and rovers with it),
# the longest modules first (tests/conftest.py orders them): most of the suite waits on
# real time (servers, rovers, PX4), so this halves it.
test: lint typecheck browser postgres
	$(BIN)/python -m pytest -n 2 --dist loadfile --no-loadscope-reorder --durations=15
	FIELDANT_TEST_DATABASE=postgres $(BIN)/python -m pytest tests/api -q

bench: $(STAMP)
	$(BIN)/fieldant bench

# requirements.lock: the exact versions of a fresh install (see its header).
lock: $(STAMP)
	{ head -3 requirements.lock; $(BIN)/pip freeze --exclude-editable; } > requirements.lock.new
	mv requirements.lock.new requirements.lock

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
