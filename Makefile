# mechgen: models/*.toml -> derive/ (SymPy) -> templates/ -> generated/ -> build/ (cc) -> runtime/ -> out/
#
#   make            set up .venv, derive the models whose content hash changed, compile
#   make regen      rewrite generated/ for every model
#   make check-generated   regenerate everything into a temporary folder and fail (with a diff) when stale
#   make demo       every study of the three mechanisms; report and plots in out/
#   make test       the test suite;  make bench: the benchmarks;  make clean
#
# Freshness is decided by content (runtime/freshness.py: the parsed model, its kind's derive modules, the
# templates, the SymPy and CasADi versions), never by file times: a fresh clone derives nothing.
PYTHON ?= python3
VENV   := .venv
VPY    := $(VENV)/bin/python
CC     ?= gcc
CFLAGS ?= $(shell cat runtime/cflags.txt)
SOFLAGS := -fPIC -shared
MODELS := $(wildcard models/*.toml)
# the test zoo's models with committed generated code (tests/generated/, the folder beside tests/models/); the
# general 6R chains among them take 0.5-1.5 min each to derive, so the tests read them from there
ZOO    := $(addprefix tests/models/,ik_test_arm7.toml ik_test_planar2.toml ik_test_rrp.toml ik_test_snake16.toml \
            rp_arm.toml spiral_pinching.toml vgt_generic_check.toml general6r_standard.toml general6r_modified.toml \
            symmetric6r.toml)
RUNTIME_C := $(wildcard runtime/c/*.c)
RUNTIME_H := $(wildcard runtime/c/*.h)
STAMP  := $(VENV)/.installed
NAMES   = $(notdir $(wildcard generated/*))
ZOO_NAMES = $(notdir $(wildcard tests/generated/*))
PYTEST_ARGS ?= -n 2 --dist loadgroup
# derivations side by side (one process each; SymPy is single-threaded): make's stale derivation, regen, the check
DERIVE_JOBS ?= 2

.PHONY: all setup models libs regen check-generated fresh demo test test-long bench clean
all: build/libmechgen_runtime.so models

# uv installs the locked wheels in seconds where pip takes a minute or two; pip is the fallback without it.
# Bytecode: not all of site-packages (70 CPU-s, most of it the libraries' own tests) but what mechgen imports
# (runtime/precompile.py, 20 s); without .pyc files every process compiles SymPy afresh (5 s an import, not 1)
UV_PIN  := uv==0.9.0
INSTALL = if [ -x $(VENV)/bin/uv ]; then $(VENV)/bin/uv pip install -q --python $(VPY) $(1); \
          else $(VPY) -m pip install -q --disable-pip-version-check $(1); fi

setup: $(STAMP)
$(STAMP): requirements.lock requirements-test.lock pyproject.toml
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	@$(VPY) -m pip install -q --disable-pip-version-check $(UV_PIN) || echo "setup: $(UV_PIN) did not install; pip installs"
	@echo "setup: requirements.lock, requirements-test.lock, this package (editable)"
	@$(call INSTALL,-r requirements.lock)
	@$(call INSTALL,-r requirements-test.lock -c requirements.lock) || \
		echo "setup: the test-only peers (requirements-test.lock: Pinocchio) did not install; their tests skip"
	@$(call INSTALL,--no-deps --no-build-isolation -e .)
	@PYTHONDONTWRITEBYTECODE= $(VPY) -m runtime.precompile
	@touch $@

# derive what is stale by content, then compile each model's generated C (a sub-make sees new folders)
models: | $(STAMP)
	@$(VPY) -m derive --stale --jobs $(DERIVE_JOBS) $(MODELS) $(ZOO)
	@$(MAKE) --no-print-directory libs

# a model's library from its committed code ($(2): generated or tests/generated), where the loader looks for it
define model_lib
build/$(1)/lib$(1).so: $(2)/$(1)/$(1).c $(2)/$(1)/$(1).h runtime/cflags.txt
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $$(SOFLAGS) -o $$@ $$< -lm
endef
$(foreach n,$(NAMES),$(eval $(call model_lib,$(n),generated)))
$(foreach n,$(ZOO_NAMES),$(eval $(call model_lib,$(n),tests/generated)))
libs: $(foreach n,$(NAMES) $(ZOO_NAMES),build/$(n)/lib$(n).so)

# one object per runtime source, so that make -j compiles them side by side (one cc call for all took 16 s)
RUNTIME_O := $(patsubst runtime/c/%.c,build/runtime_obj/%.o,$(RUNTIME_C))
build/runtime_obj/%.o: runtime/c/%.c $(RUNTIME_H) runtime/cflags.txt
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -fPIC -c -o $@ $<

build/libmechgen_runtime.so: $(RUNTIME_O)
	$(CC) $(CFLAGS) $(SOFLAGS) -o $@ $(RUNTIME_O) -lm

regen: | $(STAMP)
	$(VPY) -m derive --jobs $(DERIVE_JOBS) $(MODELS) $(ZOO)

check-generated: | $(STAMP)
	$(VPY) -m derive --check --jobs $(DERIVE_JOBS) $(MODELS) $(ZOO)

# fast staleness check by content hash and per-file digests (check-generated is the full proof)
fresh: | $(STAMP)
	@$(VPY) -m derive --fresh $(MODELS) $(ZOO)

demo: all
	$(VENV)/bin/mechgen demo --out out

# check before building: `make all` would otherwise regenerate stale code and hide it
test: fresh
	@$(MAKE) --no-print-directory -j2 all
	$(VPY) -m pytest -q $(PYTEST_ARGS)

# the tests that need a derivation no other test needs (a pinching gain variant: a minute; left out of make test)
test-long: all
	$(VPY) -m pytest -q -m long_derivation

bench: all
	@for b in bench/bench_*.py; do echo "== $$b"; $(VPY) $$b || exit 1; done

clean:
	rm -rf build out .pytest_cache

# libFuzzer runs of tests/c/fuzz_*.c (clang): FUZZ_SECONDS each; `make test` runs them for 5 s
FUZZ_SECONDS ?= 60
.PHONY: fuzz
fuzz: | $(STAMP)
	MECHGEN_FUZZ_SECONDS=$(FUZZ_SECONDS) $(VPY) -m pytest -q tests/test_c_hostile.py -k fuzz

# a model's self-contained C package for a controller (runtime/export.py):
#   make export MODEL=toz2017_offset_wrist DEST=out/toz_c [PRECISION=float]
PRECISION ?= double
.PHONY: export
export: | $(STAMP)
	@test -n "$(MODEL)" && test -n "$(DEST)" || { echo "usage: make export MODEL=<model> DEST=<dir> [PRECISION=double|float]"; exit 2; }
	$(VENV)/bin/mechgen export $(MODEL) --out $(DEST) --precision $(PRECISION)
