# `make run` and `make test` each set everything up on a fresh machine, then run.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint typecheck pytest report bench clean browser-deps network-deps bytecode \
	c-compiler

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || \
		{ echo "talkbots needs Python 3.11 or newer"; exit 1; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# Every robot, world and router is a Python process of its own: without cached bytecode each
# one compiled our modules at start (80 of its 490 ms of start-up CPU; 64 robots start at
# once). Written here, since environments such as this machine's set PYTHONDONTWRITEBYTECODE.
bytecode: $(STAMP) world/_steering.so
	$(BIN)/python -m compileall -q agents world bus schemas deploy

# An arena interval's steps and the poses they leave, in C (world/steering.py; without it
# they run in Python, slower).
# -ffp-contract=off: no fused multiply-adds, so every product rounds as Python's does.
world/_steering.so: world/steering.c world/steering.h | c-compiler
	cc -O2 -shared -fPIC -ffp-contract=off -o $@ $< -lm

c-compiler:
	@command -v cc >/dev/null || [ "$$(id -u)" != 0 ] || { apt-get update -qq && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -qq gcc libc6-dev >/dev/null; }

run: bytecode
	$(BIN)/talkbots run --robots 3 --words 2 --seed 7 --iterations 100 --dashboard save

test: lint typecheck pytest

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

typecheck: $(STAMP)
	$(BIN)/mypy

# The dashboard's browser test needs Debian's chromium (driven by Playwright) and tesseract
# (to read the names the viewer draws into its canvas).
browser-deps:
	@command -v chromium >/dev/null && command -v tesseract >/dev/null || { \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
		chromium tesseract-ocr >/dev/null; }

# The network tests make namespaces joined by veth links (iproute2), lose packets with an
# nftables rule (this kernel has no netem) and start shares over ssh to an sshd in a
# namespace; as root only, like the tests themselves.
network-deps:
	@{ command -v ip && command -v nft && command -v sshd && command -v ssh; } >/dev/null || \
		[ "$$(id -u)" != 0 ] || { apt-get update -qq && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
		iproute2 nftables openssh-server openssh-client >/dev/null; }

pytest: bytecode browser-deps network-deps
	$(BIN)/pytest -n 2 -m "not alone" tests
	$(BIN)/pytest -m alone tests

report: bytecode
	$(BIN)/talkbots report --out report

# The command of docs/benchmarks.md (about 15 minutes on 2 cores).
bench: bytecode
	$(BIN)/talkbots bench --robots 3 --robots 32 --robots 64 --iterations 500 --repeats 2 \
		--json docs/benchmarks.json --plot docs/images/iterations_vs_robots.png

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache world/_steering.so
