# Two entry points: `make demo` and `make test`. Both create .venv when it is
# missing and (re)install the package only when pyproject.toml changed.
PYTHON ?= python3.11
VENV := .venv
STAMP := $(VENV)/.installed
BIN := $(VENV)/bin

.PHONY: demo test test-fast lint clean browser

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/humoc demo --out out --force

test: $(STAMP) browser
	$(BIN)/python -m pytest

# The inner loop: everything but the full solves marked `slow` (CI runs them all).
test-fast: $(STAMP)
	$(BIN)/python -m pytest -m "not slow"

# The report's browser test needs Debian's chromium; install it where we may, never fail.
browser:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	  { APT="apt-get"; [ "$$(id -u)" = 0 ] || APT="sudo -n apt-get"; \
	    ($$APT update -qq && DEBIAN_FRONTEND=noninteractive $$APT install -y -qq chromium) \
	      >/dev/null 2>&1 || echo "chromium could not be installed: the browser test will be skipped"; }

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks examples docs
	$(BIN)/ruff format --check src tests benchmarks examples docs

clean:
	rm -rf $(VENV) out .pytest_cache
