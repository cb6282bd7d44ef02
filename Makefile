# Two commands do all the set-up on a machine with python3 and make:
#   make demo   create .venv, install, run the main job on its default scenario
#   make test   create or update .venv with the test extras, get the browser the report's
#               browser test drives where this account can (root with apt-get), run the suite
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test browser lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/testbed demo

# Debian's Chromium for tests/testbed/report/test_report_browser.py. Without root or apt-get, or
# if the install fails, those tests skip with one line that says how to get it; nothing else
# needs it.
CHROMIUM := /usr/bin/chromium
browser:
	@if [ -x $(CHROMIUM) ]; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
		echo "make: installing Debian's chromium for the browser tests"; \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium \
			>/dev/null) || echo "make: chromium could not be installed: the browser tests skip"; \
	else echo "make: no $(CHROMIUM) and no root apt-get: the browser tests skip"; fi

test: $(STAMP) browser
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .

# every benchmark, its output written into docs/performance.md "The benchmarks, as last run"
bench: $(STAMP)
	$(BIN)/python benchmarks/write_page.py

clean:
	rm -rf $(VENV) runs build *.egg-info
