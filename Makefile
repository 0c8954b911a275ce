# The two commands a newcomer needs: `make example` (the paper's Example 3 with its plots and
# a video) and `make test`. Both create the virtual environment .venv on first use.
# For developers: `make test-fast` (the tests without the `slow` marker: 5 min wall, 3.5 min CPU
# on the shared 2-core machine at load 5 to 9, 2026-12-22),
# `make lint` (ruff and the import-linter contracts of pyproject.toml), `make docs` (the MkDocs
# site in site/) and `make wheel-check` (build the wheel, install it into a fresh venv, run it).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
DOCS_STAMP := $(VENV)/.docs-stamp

.PHONY: setup browser test test-fast lint docs wheel-check example bench models clean

# After installing, `mjworm compile` compiles the numba kernels of every bundled scenario on both
# engines into numba's cache (once), so that the first run starts at once. Each step says what
# it does and how long it took here first: a fresh worktree on the shared 2-core machine,
# pip's cache empty, 2026-12-22 (`uptime` load 0.9 to 6): venv 11 s; pip 5 s; the install
# 101 s wall (59 wheels, 224 MB downloaded, 89 packages, .venv 1.2 GB); `mjworm compile` from an
# empty cache 239 s wall, 113 s CPU (load 4 to 6), and after main's issue-29 merge 197 s wall,
# 132 s CPU (load 5 to 6).
$(STAMP): pyproject.toml
	@echo "make setup: creating the virtual environment $(VENV) (about 10 s)"
	$(PYTHON) -m venv $(VENV)
	@echo "make setup: upgrading pip in $(VENV) (about 5 s)"
	$(BIN)/python -m pip install --quiet --upgrade pip
	@echo "make setup: installing mjworm (editable) and its 88 dependencies with the test tools" \
	    "(numpy, numba, mujoco, dm-control, matplotlib, pytest, ...): about 220 MB to download," \
	    "1.2 GB in $(VENV), about 2 min"
	$(BIN)/python -m pip install -e ".[test]"
	@echo "make setup: compiling the numba kernels of every bundled scenario on both engines" \
	    "(mjworm compile; 3 to 4 min of wall time, about 2 min CPU, once)"
	$(BIN)/mjworm compile
	touch $(STAMP)

setup: $(STAMP)

lint: setup
	$(BIN)/ruff check mjworm tests bench
	$(BIN)/lint-imports

# The viewer's browser tests (tests/test_viewer.py, part of `make test`) need a headless
# Chromium: $$MJWORM_CHROMIUM if set, else one on PATH, else Debian's chromium, installed here
# with apt-get (as root, or through sudo). Without apt-get it says what to install.
CHROMIUM_NAMES := chromium chromium-browser google-chrome google-chrome-stable

browser:
	@set -eu; \
	if [ -n "$${MJWORM_CHROMIUM:-}" ]; then \
	    [ -f "$$MJWORM_CHROMIUM" ] && [ -x "$$MJWORM_CHROMIUM" ] && exit 0; \
	    echo "make browser: MJWORM_CHROMIUM=$$MJWORM_CHROMIUM is not a browser; unset it, and make finds or installs Chromium" >&2; \
	    exit 1; \
	fi; \
	for name in $(CHROMIUM_NAMES); do command -v $$name >/dev/null 2>&1 && exit 0; done; \
	if ! command -v apt-get >/dev/null 2>&1; then \
	    echo "make browser: no Chromium on PATH (tried $(CHROMIUM_NAMES)) and no apt-get to install one; install Chromium, or set MJWORM_CHROMIUM to its path" >&2; \
	    exit 1; \
	fi; \
	sudo=""; [ "$$(id -u)" -eq 0 ] || sudo="sudo"; \
	echo "make browser: no Chromium found; updating apt's package lists (apt-get update)"; \
	$$sudo apt-get update -qq >/dev/null; \
	plan=$$(LC_ALL=C $$sudo apt-get install --print-uris chromium 2>/dev/null \
	    | grep -E 'newly installed|^Need to get|^After this operation' | tr '\n' ' '); \
	upgrades=$$(LC_ALL=C $$sudo apt-get install -s chromium 2>/dev/null \
	    | awk '/^Inst [^ ]+ \[/ {print $$2}' | tr '\n' ' '); \
	echo "make browser: installing Debian's chromium for the browser tests (apt-get install chromium): $$plan"; \
	[ -z "$$upgrades" ] || echo "make browser: this upgrades installed packages: $$upgrades"; \
	DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y -q chromium; \
	command -v chromium >/dev/null

# pytest exits with 5 when it collects no test: a failure here, with a message.
test: setup lint browser
	@$(BIN)/python -m pytest -q; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests: that is a failure" >&2; fi; \
	exit $$rc

test-fast: setup lint
	@$(BIN)/python -m pytest -q -m "not slow"; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test-fast: pytest collected no tests: that is a failure" >&2; fi; \
	exit $$rc

$(DOCS_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[docs]"
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict -d site

# The wheel as a user gets it: built (from a fresh build/), installed without -e into a fresh
# venv with its dependencies from the package index, and run from a folder outside the checkout
# (no $$MJWORM_TASKS), each run writing into that folder, which is removed at the end.
wheel-check: setup
	@set -eu; start=$$(date +%s); tmp=$$(mktemp -d); trap 'rm -rf "$$tmp"' EXIT; \
	rm -rf build; \
	$(BIN)/python -m pip wheel --quiet --no-deps -w "$$tmp/dist" .; \
	rm -rf build; \
	wheel=$$(ls "$$tmp"/dist/mjworm-*.whl); echo "make wheel-check: built $$(basename $$wheel)"; \
	$(BIN)/python -c 'import sys, zipfile; sys.exit(None if any(n.endswith(".dist-info/licenses/LICENSE") for n in zipfile.ZipFile(sys.argv[1]).namelist()) else "make wheel-check: the wheel carries no LICENSE")' "$$wheel"; \
	$(PYTHON) -m venv "$$tmp/venv"; \
	"$$tmp/venv/bin/python" -m pip install --quiet "$$wheel"; \
	echo "make wheel-check: installed in $$(( $$(date +%s) - start )) s"; \
	cd "$$tmp"; unset MJWORM_TASKS; \
	"$$tmp/venv/bin/python" -c 'import mjworm, sys; sys.exit(None if "site-packages" in mjworm.__file__ else "mjworm not from the wheel: " + mjworm.__file__)'; \
	"$$tmp/venv/bin/mjworm" run example1 --backend ode --set duration=1 --out "$$tmp/ode" --quiet; \
	test -s "$$tmp/ode/summary.json"; \
	"$$tmp/venv/bin/mjworm" run example1 --set duration=1 --out "$$tmp/mujoco" --quiet; \
	test -s "$$tmp/mujoco/summary.json"; \
	"$$tmp/venv/bin/python" -c 'from mjworm import suite; suite.load("worm", "example1")'; \
	echo "make wheel-check: passed (mjworm run on ode and mujoco, suite.load) in $$(( $$(date +%s) - start )) s"

example: setup
	$(BIN)/mjworm run example3 --out runs/example3 --plots --video runs/example3/example3.mp4 --force

bench: setup
	$(BIN)/mjworm bench

models: setup
	$(BIN)/mjworm models --write models

clean:
	rm -rf $(VENV) runs site build dist .pytest_cache .ruff_cache .import_linter_cache
