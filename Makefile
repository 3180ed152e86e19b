# motus: `make demo` and `make test` are the two commands a newcomer needs (see README.md).
# Both install what is missing first (scripts/setup), so they work on a fresh machine.
SHELL := /bin/bash
JOBS  ?= $(shell nproc)
PY    := $(CURDIR)/.venv/bin/python
CMAKE_PY := $(if $(wildcard $(PY)),-DMOTUS_PYTHON=ON -DPython_EXECUTABLE=$(PY) -DPYTHON_EXECUTABLE=$(PY),-DMOTUS_PYTHON=OFF)
FUZZ_SECONDS ?= 20
DEMO_AUDIO ?= assets/samples/beat2_scott_excerpt.wav

SOAK_MINUTES ?= 60

.PHONY: all build windows demo test test-quick install bench soak setup setup-runtime build-asan build-fuzz test-cpp test-asan test-python test-windows test-csharp test-fuzz clean

all: build

setup-runtime:
	@scripts/setup runtime
setup:
	@scripts/setup all

build: setup-runtime
	@cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_PY) >/dev/null
	@cmake --build build -j $(JOBS)

# Windows x64, cross-built with MinGW-w64: dist/motus-windows-x64/ and its zip (docs/windows.md).
# Dependencies are built once from Debian's sources into ~/.cache/motus/ (scripts/windows/deps).
windows:
	@JOBS=$(JOBS) scripts/windows/build

demo: build
	@scripts/demo $(DEMO_AUDIO)

# One sanitizer tree (ASan + UBSan) for the tests and the fuzzers: clang when there is one (the
# libFuzzer targets need it), else GCC without fuzzers. A tree configured with the other compiler
# is started afresh.
build-asan: setup
	@if command -v clang++ >/dev/null; then cc=clang; san="-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DMOTUS_FUZZ=ON"; \
	else cc=gcc; san=""; echo "build-asan: clang not found: GCC sanitizers, fuzzers skipped"; fi; \
	had=gcc; grep -qs "^CMAKE_CXX_COMPILER:.*clang" build-asan/CMakeCache.txt && had=clang; \
	if [ -f build-asan/CMakeCache.txt ] && [ $$had != $$cc ]; then rm -rf build-asan; fi; \
	cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" $$san \
	  -DMOTUS_SANITIZE=ON -DMOTUS_TESTS=ON -DMOTUS_PYTHON=OFF -DMOTUS_BENCH=OFF >/dev/null
	@cmake --build build-asan -j $(JOBS)

build-fuzz: build-asan

test: setup
	@$(MAKE) --no-print-directory build
	@$(MAKE) --no-print-directory test-cpp test-python test-csharp test-windows build-asan test-asan test-fuzz

# For iteration, not CI (CI runs `make test`): the release build's C++ tests without the slow
# ones and the Python tests that stop at the first failure; no sanitizer build, no fuzzing.
test-quick: setup
	@$(MAKE) --no-print-directory build
	@cd build && ctest --output-on-failure -j $(JOBS) -E Slow
	@MOTUS_BUILD=$(CURDIR)/build $(PY) -m pytest -q -x $(wildcard tests/python training/tests)

# The CLI, libmotus, motus.h, motus.pc and the shipped model under PREFIX.
PREFIX ?= /usr/local
install: build
	@cmake --install build --prefix $(PREFIX)

test-cpp:
	@cd build && ctest --output-on-failure -j $(JOBS)
test-asan:
	@cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  ctest --output-on-failure -j $(JOBS) -E Slow
test-python:
	@MOTUS_BUILD=$(CURDIR)/build $(PY) -m pytest -q $(wildcard tests/python training/tests)
test-fuzz:
	@scripts/run-fuzzers build-asan $(FUZZ_SECONDS)
# The C# binding under Mono, against the Linux build's libmotus.so (docs/unity.md).
test-csharp:
	@MOTUS_BUILD=$(CURDIR)/build $(PY) -m pytest -q tests/csharp
# The Windows build (make windows; its dependencies come from the cache after the first run)
# under Wine, against the Linux build (docs/windows.md).
test-windows: windows
	@MOTUS_BUILD=$(CURDIR)/build $(PY) -m pytest -q tests/windows

# Every figure as a ratio against a baseline run beside it: features vs real time, the model vs
# OpenBLAS on its own shapes and vs the PyTorch twin, rendering vs the default avatar, batch
# rendering (clips per minute) vs the CLI run once per clip.
bench: setup
	@$(MAKE) --no-print-directory build
	@build/bin/motus bench features
	@build/bin/motus bench model --compare-torch
	@build/bin/motus bench render $(foreach a,$(wildcard ../shared/data/avatars/*.vrm),--avatar $(a))
	@build/bin/motus bench batch --clips 48

# Long live run (benchmark, not a test): real speech looped, VMC + 720p offscreen; see README.
soak: setup
	@$(MAKE) --no-print-directory build
	@scripts/soak $(SOAK_MINUTES)

clean:
	rm -rf build build-asan build-fuzz build-windows dist
