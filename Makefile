# Two commands: `make demo` and `make test`. Each bootstraps .venv on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test bench clean lorene

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,viz,gw]'
	@touch $(STAMP)

# LORENE (optional, GPL-2; issue 9): installed with apt where apt and root (or sudo -n) are
# available, then its bridge is built in lorene/build. Never fails: without it the LORENE
# tests are skipped with a one-line reason.
LORENE_PKGS := liblorene-dev lorene-codes-src liblorene-export-debian0 gfortran g++ make
lorene:
	@if ! dpkg -s $(LORENE_PKGS) >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then \
	  SUDO=$$( [ "$$(id -u)" = 0 ] && echo "" || echo "sudo -n" ); \
	  { $$SUDO apt-get install -y -qq $(LORENE_PKGS) >/dev/null 2>&1 \
	    || { $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq $(LORENE_PKGS); } \
	    >/dev/null 2>&1; } || echo "LORENE: apt-get install failed; its tests will be skipped"; fi
	@if dpkg -s $(LORENE_PKGS) >/dev/null 2>&1; then \
	  $(MAKE) -s -C lorene >/dev/null 2>&1 || echo "LORENE: building lorene/ failed"; fi

test: $(STAMP) lorene
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -rs

demo: $(STAMP)
	$(MAKE) -C pipelines demo

bench: $(STAMP)
	$(MAKE) -C pipelines bench

clean:
	rm -rf pipelines/out .pytest_cache
	find . -name __pycache__ -prune -not -path './.venv/*' -exec rm -rf {} +
