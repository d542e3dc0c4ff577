# Quickstart: `make demo` and `make test`. Each first installs what is missing (system
# packages via tools/bootstrap.sh, then a .venv with the build tools and hybridreg in editable
# mode) and then runs. On a set-up machine the setup part costs well under a second: the
# package is rebuilt only when something under cpp/ or bench/, CMakeLists.txt or
# pyproject.toml is newer than the install stamp. Python changes are live (editable install).
#
#   make test        pytest (PYTEST_ARGS="-k foo" to narrow it)
#   make demo        the `hybridreg demo` console script
#   make bench       the C++ benchmark binary (BENCH_ARGS=... passed through)
#   make wheel       dist/: the sdist and a self-contained manylinux wheel (auditwheel repair)
#   make sanitize    pytest against an ASan+UBSan build, in .venv-sanitize
#   make lint        check C++ (clang-format) and Python (ruff) style and the package's
#                    types (mypy); changes no file
#   make fuzz        deep fuzzing, not in CI: hypothesis (FUZZ_EXAMPLES per property) and
#                    libFuzzer under ASan+UBSan (FUZZ_RUNS executions in FUZZ_JOBS processes,
#                    logs in build/fuzz/fuzz-*.log); make -j2 fuzz runs the two at once
#                    (fuzz-hypothesis, fuzz-libfuzzer)
#   make clean       remove build/, dist/ and the virtual environments
#   V=1              show the CMake/compiler output of the package build

PYTHON ?= python3
VENV := .venv
SAN_VENV := .venv-sanitize

# Must match [build-system].requires in pyproject.toml: the dev install uses no isolation.
BUILD_TOOLS := "scikit-build-core>=0.10" "pybind11>=2.12" ninja
# cmake from PyPI only when no cmake >= 3.18 is on PATH (Debian 11+ and Ubuntu 22.04 have one).
# Recursively expanded, so it runs only when a venv is being set up.
PIP_CMAKE = $(shell v=$$(cmake --version 2>/dev/null | sed -n 's/^cmake version //p'); \
	[ -n "$$v" ] && [ "$$(printf '3.18\n%s\n' "$$v" | sort -V | head -n1)" = 3.18 ] || echo cmake)

# What the compiled part is made from. Directories are listed too (as dir/.), so that adding
# or removing a file, which changes its directory's mtime, also triggers a rebuild. The /.
# matters: a plain "bench" would name the phony target bench, not the directory.
# The Python package's folders too: the editable install maps each module to its file, so a
# module added, moved or removed needs a reinstall (a few seconds when nothing compiles).
BUILD_INPUTS := $(shell find cpp bench -type d -printf '%p/.\n' -o -print 2>/dev/null) \
	$(shell find python -type d -not -name __pycache__ -printf '%p/.\n' 2>/dev/null) \
	CMakeLists.txt pyproject.toml

PIP_INSTALL = pip install --no-build-isolation -Ceditable.verbose=false $(if $(V),-v,-q) -e ".[test,lint]"

LINT_CPP := $(shell find cpp bench examples -name '*.cpp' -o -name '*.hpp' 2>/dev/null)
LINT_PYTHON := python tests bench

.DEFAULT_GOAL := help
.PHONY: help setup system test demo bench wheel sanitize lint fuzz fuzz-hypothesis fuzz-libfuzzer \
	clean

help:
	@sed -n 's/^#   //p' $(firstword $(MAKEFILE_LIST))

setup: system $(VENV)/.hybridreg-installed

# Always runs (it is the cheap check); the stamps below only wait for it (order-only).
system:
	@PYTHON="$(PYTHON)" tools/bootstrap.sh $(VENV)

# A fresh venv with an up-to-date pip (older pips mishandle -C config settings for editable
# installs) and the build tools.
%/.build-tools: | system
	$(PYTHON) -m venv $*
	$*/bin/python -m pip install -q --upgrade pip
	$*/bin/python -m pip install -q $(BUILD_TOOLS) $(PIP_CMAKE)
	touch $@

# The stamp is taken *before* the build and moved in place after it, so a source edited while
# the build runs is newer than the stamp and triggers the next rebuild.
$(VENV)/.hybridreg-installed: $(BUILD_INPUTS) $(VENV)/.build-tools
	@echo "Building hybridreg into $(VENV) (incremental in build/; the first build compiles for" \
		"about 4 min on 2 cores, under 1 min when ccache already holds the objects)"
	touch $@.tmp
	$(VENV)/bin/python -m $(PIP_INSTALL) -Cbuild-dir=build/{wheel_tag}
	mv $@.tmp $@

test: setup
	$(VENV)/bin/python -m pytest -q $(PYTEST_ARGS)

demo: setup
	$(VENV)/bin/hybridreg demo

# Installed into the venv's bin/ by the package install, so always as fresh as the module.
bench: setup
	$(VENV)/bin/hybridreg-bench $(BENCH_ARGS)

# The release files. The wheel is built without isolation in its own persistent build dir
# (so a rebuild is incremental), then `auditwheel repair` copies the shared libraries Debian's
# Ceres links (glog, gflags, BLAS, LAPACK, SuiteSparse, ...) into it and tags it with the
# oldest manylinux that they allow. auditwheel runs patchelf from PATH, hence the venv's bin/
# in front. The build dir is as deep as build/<wheel tag>: ccache sees paths relative to the
# source tree from the build dir, so at the same depth it serves the dev build's objects.
WHEEL_TOOLS := build auditwheel patchelf
WHEEL_BUILD := build/wheel
WHEEL_RAW := build/wheel-unrepaired

wheel: setup
	$(VENV)/bin/python -m pip install -q $(WHEEL_TOOLS)
	rm -rf dist $(WHEEL_RAW)
	$(VENV)/bin/python -m build -q --no-isolation --sdist --outdir dist
	$(VENV)/bin/python -m build -q --no-isolation --wheel --outdir $(WHEEL_RAW) \
		-Cbuild-dir=$(WHEEL_BUILD)
	PATH="$(CURDIR)/$(VENV)/bin:$$PATH" $(VENV)/bin/auditwheel repair -w dist $(WHEEL_RAW)/*.whl
	@ls -l dist

# ASan+UBSan build in its own venv and build dir. RelWithDebInfo and no stripping give
# readable stack traces. python itself is not instrumented, so the ASan runtime must be
# preloaded; leak detection is off because CPython "leaks" by design at exit.
# libstdc++ is preloaded right after libasan because python does not link it: without it,
# ASan finds no real __cxa_throw at start-up and the first C++ exception thrown by any
# extension (ours: std::invalid_argument -> ValueError) dies in "CHECK failed ... __cxa_throw".
# --capture=sys: pytest's default fd capture would swallow the sanitizer report when the
# process aborts, leaving only a bare failure.
$(SAN_VENV)/.hybridreg-installed: $(BUILD_INPUTS) $(SAN_VENV)/.build-tools
	@echo "Building hybridreg with sanitizers into $(SAN_VENV)"
	touch $@.tmp
	$(SAN_VENV)/bin/python -m $(PIP_INSTALL) -Cbuild-dir=build/sanitize \
		-Ccmake.define.HYBRIDREG_SANITIZE=ON -Ccmake.build-type=RelWithDebInfo -Cinstall.strip=false
	mv $@.tmp $@

# test_cpp_package.py and test_wheel.py are left out: they build uninstrumented code of their own.
sanitize: system $(SAN_VENV)/.hybridreg-installed
	LD_PRELOAD="$$(gcc -print-file-name=libasan.so) $$(gcc -print-file-name=libstdc++.so)" \
		ASAN_OPTIONS=detect_leaks=0 \
		UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
		$(SAN_VENV)/bin/python -m pytest -q --capture=sys \
		--ignore=tests/test_cpp_package.py --ignore=tests/test_wheel.py $(PYTEST_ARGS)

# Every check runs, even after one fails, so a single run lists all the problems.
lint: setup
	@PYTHON="$(PYTHON)" tools/bootstrap.sh --lint $(VENV)
	@status=0; \
	clang-format --dry-run -Werror $(LINT_CPP) || status=1; \
	$(VENV)/bin/ruff check $(LINT_PYTHON) || status=1; \
	$(VENV)/bin/ruff format --check $(LINT_PYTHON) || status=1; \
	$(VENV)/bin/mypy || status=1; \
	exit $$status

# Deep fuzzing (tests/fuzz/, cpp/fuzz/). The hypothesis part runs the fuzz_*.py files, which
# `make test` does not collect; the libFuzzer part builds the core with clang in build/fuzz
# and first replays cpp/fuzz/regressions (inputs that once failed, kept as regression tests).
# nice: it runs for minutes and should not slow a build next to it.
FUZZ_EXAMPLES ?= 10000
FUZZ_RUNS ?= 1000000
# libFuzzer jobs at once (one per core); FUZZ_RUNS are shared among them.
FUZZ_JOBS ?= 2
FUZZ_BUILD := build/fuzz

fuzz: fuzz-hypothesis fuzz-libfuzzer

fuzz-hypothesis: setup
	HYBRIDREG_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) nice -n 10 $(VENV)/bin/python -m pytest -q \
		-p no:cacheprovider --hypothesis-show-statistics tests/fuzz/fuzz_*.py $(PYTEST_ARGS)

fuzz-libfuzzer: setup
	@PYTHON="$(PYTHON)" tools/bootstrap.sh --fuzz $(VENV)
	cmake -S . -B $(FUZZ_BUILD) -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
		-DHYBRIDREG_PYTHON=OFF -DHYBRIDREG_FUZZ=ON $(if $(V),,> /dev/null)
	nice -n 10 cmake --build $(FUZZ_BUILD) --target hybridreg-fuzz
	$(VENV)/bin/python cpp/fuzz/make_seeds.py $(FUZZ_BUILD)/seeds
	mkdir -p $(FUZZ_BUILD)/corpus
	rm -f $(FUZZ_BUILD)/fuzz-*.log
	cd $(FUZZ_BUILD) && UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 nice -n 10 ./hybridreg-fuzz \
		-jobs=$(FUZZ_JOBS) -workers=$(FUZZ_JOBS) -runs=$$(( $(FUZZ_RUNS) / $(FUZZ_JOBS) )) \
		-max_len=2048 -timeout=60 -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix=./ \
		corpus seeds $(CURDIR)/cpp/fuzz/regressions
	@grep -h -E "stat::(number_of_executed_units|average_exec_per_sec)" $(FUZZ_BUILD)/fuzz-*.log
	@! grep -l -E "ERROR: (libFuzzer|AddressSanitizer|LeakSanitizer)|runtime error|deadly signal" \
		$(FUZZ_BUILD)/fuzz-*.log

clean:
	rm -rf build dist $(VENV) $(SAN_VENV)
