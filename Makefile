# Fractal metamorphosis render pipeline: one IFS becomes another, filmed with POV-Ray.
#
#   make movie CONFIG=cloud.yaml     every stage, up to OUTPUT/NAME/NAME.mp4
#   make movie QUALITY=final         the same film at full quality, in OUTPUT/NAME-final/
#   make test                        the test suite (sets itself up on a fresh machine)
#
# Stages are file targets (their stamps), so a second `make movie` does nothing and
# `make -j` renders frames in parallel.  `make help` lists every target.

.DELETE_ON_ERROR:
.SUFFIXES:
.DEFAULT_GOAL := help
SHELL := /bin/bash

CONFIG ?= cloud.yaml
OUTPUT ?= output
# QUALITY=final: the config's final preset (full HD, antialiased, motion blur), rendered into
# OUTPUT/NAME-final/; empty: the config's own quality key (draft unless it says otherwise).
QUALITY ?=
QFLAG := $(if $(QUALITY),--quality $(QUALITY))
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIPE := $(PY) -m pipeline
# Counted once: a `?=` would be expanded, and run nproc in a shell, at every use of JOBS.
ifeq ($(origin JOBS),undefined)
JOBS := $(shell nproc 2>/dev/null || echo 2)
endif
SETUP := $(VENV)/.installed
# The chaos game's, the density renderer's, the cloud's and the sphere files' loops compiled
# ahead of time (pipeline/maths/native.py, whose _SOURCES these are): a process loads them in a
# millisecond instead of numba in 0.5 s.
KERNEL_SOURCES := $(addprefix pipeline/maths/,chaos.py splat.py slab.py numerals.py native.py \
                    native_build.py)
KERNELS := pipeline/maths/__pycache__/kernels.stamp
# Every film starts two or more Python processes, each importing most of the package: where the
# environment says not to write bytecode (PYTHONDONTWRITEBYTECODE, common in containers), each
# of them compiled it all again, 0.2-0.3 s before the first POV-Ray.  The caches go to the
# package's __pycache__ folders, which git ignores (numba's cache is there too); PYCACHE=no
# leaves the environment's setting as it is (a checkout that must stay untouched).
PYCACHE ?= yes
ifeq ($(PYCACHE),yes)
unexport PYTHONDONTWRITEBYTECODE
endif

# Frames are independent: render one group of frames per core.  A -j given on the command
# line takes precedence.  Each group runs POV-Ray with render.threads threads, so keep
# JOBS x render.threads <= cores (render.threads is 1 unless a config says otherwise).
MAKEFLAGS += -j$(JOBS)

# Every goal but these works on one config and reads its generated include: the stage goals
# (locus, path, points, scenes, frames, movie: one per stage of pipeline/stages/graph.py),
# their rules, and the config's folder D and NAME.
NO_CONFIG_GOALS := help setup tools test-tools test test-fast golden bench
ifneq ($(filter-out $(NO_CONFIG_GOALS),$(MAKECMDGOALS)),)
# Make names files by their paths, and its recipes hand them to a shell: a path with a space or
# one of these characters would be misread (a `$` is even expanded before anything sees it), so
# it is refused in one line.  `python -m pipeline` takes any path the file system allows.
UNSAFE_CHARS := $$ % : ; = \# " ' ` * ? [ ] ( ) { } < > | & ! ~
unsafe = $(or $(filter-out 1,$(words $(value $(1)))),$(strip $(foreach c,$(UNSAFE_CHARS),$(findstring $(c),$(value $(1))))),$(findstring \,$(value $(1))))
refuse = $(error $(1) "$(value $(1))": make cannot use a path with a space or any of $(UNSAFE_CHARS) \ ; run .venv/bin/python -m pipeline movie CONFIG --output DIR instead, which takes any path)
$(if $(call unsafe,OUTPUT),$(call refuse,OUTPUT))
$(if $(call unsafe,CONFIG),$(call refuse,CONFIG))
$(if $(call unsafe,CURDIR),$(call refuse,CURDIR))
PLAN := $(OUTPUT)/.make/$(subst /,__,$(CONFIG))$(if $(QUALITY),.$(QUALITY)).mk
# When the plan is made (from nothing, or after a change), its own process goes on to the goal
# if that is one stage that one Python process brings up to date (`make movie`): another
# process would import the same modules again, 0.2 s before the first frame.  Make then reads
# the new plan, finds the goal done and, restarted for the plan, says nothing of it (-s).
# Not with -n, -q or -t, for which Make still makes the plan but must do nothing else.
ONE_PROCESS_GOALS := correspondence locus path points scenes movie preview
DRY_RUN := $(strip $(foreach flag,n q t,$(findstring $(flag),$(firstword -$(MAKEFLAGS)))))
THEN := $(if $(DRY_RUN),,$(if $(filter 1,$(words $(MAKECMDGOALS))),$(filter $(ONE_PROCESS_GOALS),$(MAKECMDGOALS))))
ifneq ($(and $(MAKE_RESTARTS),$(THEN)),)
MAKEFLAGS += -s
endif
include $(PLAN)
# A plan that was written whole survives a failed or stopped goal after it.
.PRECIOUS: $(PLAN)
# Re-planned when what the plan was made from changed (PLAN_DEPS, which the plan lists: the
# config, its IFS files, the package's code, the styles), when one of those is gone, or with
# another -j; the plan rewrites the stage keys whose inputs changed, which makes Make restart.
$(PLAN): $(if $(PLAN_DEPS),$(wildcard $(PLAN_DEPS)),FORCE) \
         $(if $(filter-out $(wildcard $(PLAN_DEPS)),$(PLAN_DEPS)),FORCE) \
         $(if $(filter $(JOBS),$(PLAN_JOBS)),,FORCE) | $(SETUP) $(KERNELS) tools
	$(if $(THEN),,@)$(strip $(PIPE) plan $(CONFIG) --output $(OUTPUT) --makefile $@ --jobs $(JOBS) \
	    $(QFLAG) $(if $(THEN),--then $(THEN)))
endif

## help: list the targets
.PHONY: help
help:
	@echo "Usage: make TARGET [CONFIG=name-or-path.yaml] [OUTPUT=dir]"
	@echo
	@echo "The stages of CONFIG (each brings the ones before it up to date; movie does all):"
	@$(PYTHON) -m pipeline stages --make-help
	@echo
	@grep -E '^## ' $(MAKEFILE_LIST) | sed -e 's/^## /  /' -e 's/: /\t/' | expand -t 14

## setup: create .venv with the pinned Python packages, compile the loops, install POV-Ray and ffmpeg
.PHONY: setup
setup: $(SETUP) $(KERNELS) tools

# The package itself is installed editable (the checkout is what runs), with the venv's own
# setuptools, so setting up fetches nothing but the pinned packages.
$(SETUP): requirements.txt pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --disable-pip-version-check -r requirements.txt
	$(VENV)/bin/pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $@

# Built again when a loop's source changes (or the packages); a process never loads a build for
# other sources (its name carries their digest), and where none can be built numba's JIT serves.
$(KERNELS): $(KERNEL_SOURCES) $(SETUP)
	$(PY) -m pipeline.maths.native_build
	@touch $@

## tools: install Debian's povray and ffmpeg when missing (as root; otherwise say how)
.PHONY: tools
tools:
	@if command -v povray >/dev/null && command -v ffmpeg >/dev/null \
	    && command -v ffprobe >/dev/null; then exit 0; fi; \
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y povray ffmpeg; \
	else \
	    echo "POV-Ray and ffmpeg are needed; install them with:" \
	         "sudo apt-get update && sudo apt-get install -y povray ffmpeg" >&2; exit 1; \
	fi

## slurm: write SLURM jobs for CONFIG under OUTPUT/NAME/slurm/ (SUBMIT=1 submits them)
.PHONY: slurm
slurm: | $(SETUP)
	$(PIPE) slurm $(CONFIG) --output $(OUTPUT) $(if $(filter 1,$(SUBMIT)),--submit)

## clean: remove CONFIG's outputs (OUTPUT/NAME)
.PHONY: clean
clean:
	rm -rf -- "$(D)" "$(PLAN)"

## test: run the test suite, golden frames included
.PHONY: test
test: $(SETUP) $(KERNELS) tools test-tools
	$(PY) -m pytest -q

## test-fast: the tests that need neither POV-Ray nor ffmpeg (about a minute)
.PHONY: test-fast
test-fast: $(SETUP) $(KERNELS)
	$(PY) -m pytest -q -m "not slow"

## test-tools: install Debian's chromium when missing (the report page's browser test)
.PHONY: test-tools
test-tools:
	@if command -v chromium >/dev/null; then exit 0; fi; \
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y chromium; \
	else \
	    echo "note: the report's browser test needs Chromium (sudo apt-get update && sudo apt-get install -y chromium); it is skipped until then" >&2; \
	fi

## golden: re-render the golden-frame references (the only thing that rewrites them;
##   CASES="loop-shapes or loop-clouds" limits it to some cases, as pytest -k does)
.PHONY: golden
golden: $(SETUP) $(KERNELS) tools
	PIPELINE_REGENERATE_GOLDEN=1 $(PY) -m pytest -q -m golden $(if $(CASES),-k "$(CASES)")

## bench: time the stages (locus cells/s, movie per stage, render scaling)
.PHONY: bench
bench: $(SETUP) $(KERNELS) tools
	$(PY) -m tests.bench

.PHONY: FORCE
FORCE:
