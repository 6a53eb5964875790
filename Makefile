# One virtual environment, created on first use and reused after.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,bench]'
	touch $(STAMP)

demo: $(STAMP)  ## run the main job: a full simulated team session
	rm -rf runs/demo
	$(VENV)/bin/mixteam run deploy/demo.toml --out runs/demo

test: $(STAMP)  ## run the test suite (slow studies excluded)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(VENV)/bin/mixteam bench protocol --out runs/bench-protocol.json

clean:
	rm -rf $(VENV) runs
