# lps top-level entry points. `make demo` and `make test` set everything up on a fresh Debian 12.
SHELL := /bin/bash
.DEFAULT_GOAL := build

BUILD_DIR   ?= build
ASAN_DIR    ?= build-asan
FUZZ_DIR    ?= build-fuzz
VENV        ?= .venv
# Debian's own interpreter, not whatever python3 comes first on PATH: the venv must be reproducible.
SYSTEM_PYTHON ?= /usr/bin/python3
JOBS        ?= $(shell nproc)
PY          := $(VENV)/bin/python
PY_DIRS     := host tests/python tests/vectors scripts hardware bench

# Debian 12 packages the project needs to build, test, benchmark and demo.
APT_PACKAGES := build-essential cmake ninja-build pkg-config clang libclang-rt-dev clang-format \
  libeigen3-dev libopencv-dev libcamera-dev libgpiod-dev gpiod libopengv-dev libbenchmark-dev \
  googletest libgtest-dev libgmock-dev nlohmann-json3-dev libyaml-cpp-dev \
  python3 python3-venv python3-dev gpsd gpsd-clients

.PHONY: deps apt-deps venv build asan fuzz test test-cpp test-py test-asan fuzz-smoke bench demo \
        format format-check clean hil

deps: apt-deps venv

apt-deps:
	@bash scripts/ensure_apt.sh $(APT_PACKAGES)

venv: $(VENV)/.stamp

$(VENV)/.stamp: host/pyproject.toml requirements-dev.txt
	@test -x $(PY) || $(SYSTEM_PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements-dev.txt
	$(PY) -m pip install --quiet -e host
	@touch $@

$(BUILD_DIR)/build.ninja:
	cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release

build: apt-deps $(BUILD_DIR)/build.ninja
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: deps build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)
	bash scripts/run_pytest.sh $(PY) tests/python

test-cpp: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

test-py: venv build
	bash scripts/run_pytest.sh $(PY) tests/python

# C++ tests again under AddressSanitizer + UndefinedBehaviorSanitizer (called by .ci/run).
asan: apt-deps
	cmake -S . -B $(ASAN_DIR) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLPS_SANITIZE=ON \
	  -DLPS_BUILD_BENCH=OFF
	cmake --build $(ASAN_DIR) -j $(JOBS)

test-asan: asan
	cd $(ASAN_DIR) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
	  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ctest --output-on-failure -j $(JOBS)

# libFuzzer targets, built with Debian's clang.
fuzz: apt-deps
	CXX=clang++ cmake -S . -B $(FUZZ_DIR) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLPS_FUZZ=ON \
	  -DLPS_BUILD_BENCH=OFF -DLPS_BUILD_TESTS=OFF -DLPS_WITH_HARDWARE=OFF
	cmake --build $(FUZZ_DIR) -j $(JOBS)

FUZZ_SECONDS ?= 60
fuzz-smoke: fuzz
	bash scripts/fuzz_smoke.sh $(FUZZ_DIR)/bin $(FUZZ_SECONDS)

bench: deps build
	bash scripts/run_bench.sh $(BUILD_DIR)

demo: deps build
	bash scripts/demo.sh $(BUILD_DIR)

# beacond on gpio-sim, the libcamera source on vimc and lpsd on a UART, in a Debian 6.1 kernel
# under qemu (docs/hil.md); downloads and builds are cached in build/hil (HIL_DIR).
hil: venv build
	BUILD_DIR=$(BUILD_DIR) PY=$(PY) bash scripts/hil/hil.sh

format:
	find firmware beacon_controller tests bench -name '*.cpp' -o -name '*.hpp' | xargs clang-format -i
	$(PY) -m ruff format $(PY_DIRS)
	$(PY) -m ruff check --fix $(PY_DIRS)

format-check:
	find firmware beacon_controller tests bench -name '*.cpp' -o -name '*.hpp' | \
	  xargs clang-format --dry-run --Werror
	$(PY) -m ruff format --check $(PY_DIRS)
	$(PY) -m ruff check $(PY_DIRS)

clean:
	rm -rf $(BUILD_DIR) $(ASAN_DIR) $(FUZZ_DIR)
