# The two commands a newcomer needs: `make example` (the paper's Example 3 with its plots and
# a video) and `make test`. Both create the virtual environment .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: setup test lint example bench models clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

setup: $(STAMP)

lint: setup
	$(BIN)/ruff check mjworm tests bench

test: setup lint
	@$(BIN)/python -m pytest -q; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests: that is a failure" >&2; fi; \
	exit $$rc

example: setup
	$(BIN)/mjworm run example3 --out runs/example3 --plots --video runs/example3/example3.mp4 --force

bench: setup
	$(BIN)/mjworm bench

models: setup
	$(BIN)/python -m mjworm.engines.mujoco.model --write models

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache
