# mechgen: models/*.toml -> derive/ (SymPy) -> templates/ -> generated/ -> build/ (cc) -> runtime/ -> out/
#
#   make            set up .venv, derive + generate what changed, compile
#   make regen      rewrite generated/ for every model
#   make check-generated   fail (with a diff) when generated/ is stale
#   make demo       every study of the three mechanisms; report and plots in out/
#   make test       the test suite;  make bench: the benchmarks;  make clean
PYTHON ?= python3
VENV   := .venv
VPY    := $(VENV)/bin/python
CC     ?= gcc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic
SOFLAGS := -fPIC -shared
MODELS := $(wildcard models/*.toml)
RUNTIME_C := $(wildcard runtime/c/*.c)
RUNTIME_H := $(wildcard runtime/c/*.h)
STAMP  := $(VENV)/.installed

.PHONY: all setup regen check-generated demo test bench clean
all: build/libmechgen_runtime.so models

setup: $(STAMP)
$(STAMP): requirements.lock requirements-test.lock pyproject.toml
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install -q --disable-pip-version-check -r requirements.lock
	$(VPY) -m pip install -q --disable-pip-version-check -r requirements-test.lock
	$(VPY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@

# Per-model rules (derive when the model file or the modules its kind imports change; compile
# when generated code changes) are written by `python -m derive --deps`.
build/models.mk: $(MODELS) derive/kinds.py derive/__main__.py | $(STAMP)
	$(VPY) -m derive --deps $@ $(MODELS)
include build/models.mk

models: $(MODEL_LIBS)

build/libmechgen_runtime.so: $(RUNTIME_C) $(RUNTIME_H)
	@mkdir -p build
	$(CC) $(CFLAGS) $(SOFLAGS) -o $@ $(RUNTIME_C) -lm

regen: $(STAMP)
	$(VPY) -m derive $(MODELS)

check-generated: $(STAMP)
	$(VPY) -m derive --check $(MODELS)

demo: all
	$(VENV)/bin/mechgen demo --out out

# check before building: `make all` would otherwise regenerate stale code and hide it
test: check-generated
	$(MAKE) --no-print-directory all
	$(VPY) -m pytest -q

bench: all
	@for b in bench/bench_*.py; do echo "== $$b"; $(VPY) $$b || exit 1; done

clean:
	rm -rf build out .pytest_cache
