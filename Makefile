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

demo: $(STAMP)  ## run the main job: a full kitting session in SAPIEN physics
	rm -rf runs/kitting
	$(VENV)/bin/mixteam run deploy/kitting.toml --out runs/kitting
	$(VENV)/bin/mixteam report runs/kitting

test: $(STAMP)  ## run the test suite (slow studies excluded)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(VENV)/bin/mixteam bench protocol --out runs/bench-protocol.json

clean:
	rm -rf $(VENV) runs
