# `make run` and `make test` each set everything up on a fresh machine, then run.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint typecheck pytest report bench clean browser-deps network-deps

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || \
		{ echo "talkbots needs Python 3.11 or newer"; exit 1; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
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

pytest: $(STAMP) browser-deps network-deps
	$(BIN)/pytest -n 2 -m "not alone" tests
	$(BIN)/pytest -m alone tests

report: $(STAMP)
	$(BIN)/talkbots report --out report

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
