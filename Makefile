# Two commands for a fresh machine (Python 3.10+ and the system GL libraries):
#   make demo   - run the built-in demo (a window with a display, headless capture without)
#   make test   - run the test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: demo test bench venv clean

$(BIN)/morphplayer: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@

venv: $(BIN)/morphplayer

demo: venv
	$(BIN)/morphplayer demo

test: venv
	$(BIN)/python -m pytest -q

bench: venv
	$(BIN)/python -m pip install -q pybvh bvhio
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) build *.egg-info
