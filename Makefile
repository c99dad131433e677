# Two commands for a fresh machine (Python 3.10+ and the system GL libraries):
#   make demo   - run the built-in demo (a window with a display, headless capture without)
#   make test   - run the test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: demo test bench venv constraints clean

# The venv takes the versions CI was tested with (constraints.txt); a plain
# `pip install .` elsewhere still resolves the latest that pyproject.toml allows.
$(BIN)/morphplayer: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[test]'
	touch $@

venv: $(BIN)/morphplayer

demo: venv
	$(BIN)/morphplayer demo

test: venv
	$(BIN)/python -m pytest -q

bench: venv
	$(BIN)/python -m pip install -q pybvh bvhio
	$(BIN)/python benchmarks/run_all.py

# Refresh constraints.txt: upgrade the venv to the latest pyproject.toml allows
# and pin what it then holds (setuptools too: the wheel test builds with it);
# run `make test` and commit the file if it passes.
constraints: venv
	$(BIN)/python -m pip install -q --upgrade -e '.[test]'
	{ sed -n '/^#/p' constraints.txt; $(BIN)/python -m pip freeze --all --exclude pip --exclude-editable; } > constraints.txt.new
	mv constraints.txt.new constraints.txt

clean:
	rm -rf $(VENV) build *.egg-info
