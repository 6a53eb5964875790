# One virtual environment, created on first use and reused after.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test bench clean browser docs site

# The browser tests drive Debian's Chromium through Playwright (no browser download works here).
CHROMIUM ?= /usr/bin/chromium

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,bench,lab]'
	$(PY) -m planner.engine  # compile the engine's numba kernels once, into numba's cache
	touch $(STAMP)

demo: $(STAMP)  ## run the main job: a full kitting session in SAPIEN physics
	rm -rf runs/kitting
	$(VENV)/bin/mixteam run deploy/kitting.toml --out runs/kitting
	$(VENV)/bin/mixteam report runs/kitting

browser: $(CHROMIUM)  ## Debian's Chromium for the tablet and report tests
$(CHROMIUM):
	@command -v apt-get >/dev/null || { echo "no $(CHROMIUM) and no apt-get: install Chromium and set CHROMIUM=path"; exit 1; }
	@if [ "$$(id -u)" != 0 ]; then SUDO=sudo; fi; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq chromium >/dev/null

# Test files side by side (pytest-xdist): most tests wait on sessions of other processes, so more workers than
# cores help (2 cores: 25 min in one process; 14.5 min in three on a fresh clone); a file stays on one worker, its
# module fixtures once
TEST_WORKERS ?= 3

test: $(STAMP) $(CHROMIUM)  ## run the test suite (slow studies excluded)
	$(PY) -m planner.engine  # the kernels' cache up to date (seconds when it is; compiles after an edit)
	MIXTEAM_CHROMIUM=$(CHROMIUM) $(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile --durations=25

docs: $(STAMP)  ## write the manual's generated pages (docs/reference/: protocol, parameters, CLI)
	$(PY) -m deploy.docs_pages

site: docs  ## build the manual (docs/, mkdocs.yml) into site/; strict: a broken link or a page left out fails
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

bench: $(STAMP)
	$(VENV)/bin/mixteam bench protocol --out runs/bench-protocol.json

clean:
	rm -rf $(VENV) runs site
