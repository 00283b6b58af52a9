# Thin wrapper over CMake: `make demo` runs the main job, `make test` the test
# suite. Both install the Debian packages they need first (tools/install-deps.sh).
# The build directories are CMakePresets.json's (release, tsan, fuzz).
BUILD := build
TSAN_BUILD := build-tsan
FUZZ_BUILD := build-fuzz
JOBS ?= $(shell nproc)
# CI sets CI=true: warnings become errors there.
WERROR ?= $(if $(CI),ON,OFF)
IBR := $(BUILD)/tools/ibr
DEMO_OUT ?= out/demo

PREFIX ?= /usr/local

.PHONY: all deps grpcurl ghz configure build install test test-docker tsan demo clean fuzz

all: build

deps:
	bash tools/install-deps.sh

# grpcurl (Go, through the module proxy) for tests/net/grpcurl_test.sh, which
# is skipped where it cannot be installed.
grpcurl:
	bash tools/install-grpcurl.sh || echo "grpcurl not installed: net/grpcurl_test will be skipped"

# ghz (Go, the same way) for `ibr bench tracker`, whose smoke test is skipped
# where it cannot be installed.
ghz:
	bash tools/install-ghz.sh || echo "ghz not installed: the bench tracker smoke test will be skipped"

configure: deps
	cmake --preset release -DIBR_WERROR=$(WERROR)

build: configure
	cmake --build $(BUILD) -j $(JOBS)

# `ibr` and `ibrd` into $(PREFIX)/bin (default /usr/local/bin, on the PATH;
# `make install PREFIX=~/.local` needs no root).
install: build
	cmake --install $(BUILD) --prefix $(PREFIX)

# ctest runs last, so that its summary closes the output.
test: build grpcurl ghz
	$(MAKE) tsan
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS) -LE docker

# The deploy smoke tests (label docker): docker-compose, then the Docker Swarm
# stack on the same images; they build the base image and the images, minutes;
# .ci/run runs them where a Docker engine answers.
test-docker: build
	ctest --test-dir $(BUILD) --output-on-failure -L docker

# The concurrency stress test of the buffer service under ThreadSanitizer.
# Warnings are the main build's job: instrumented code draws false
# maybe-uninitialized warnings from Eigen, so -Werror stays off here.
tsan: deps
	cmake --preset tsan
	cmake --build --preset tsan -j $(JOBS)
	TSAN_OPTIONS=halt_on_error=1 $(TSAN_BUILD)/tests/buffer_buffer_service_test

# The main job: a tracker, an origin and 3 peers with shards of the corridor as
# child processes on loopback, and a viewer flying the thesis's walk through
# them (`ibr demo --help`). Results in $(DEMO_OUT)/: demo.mp4, frames.csv,
# summary.json (timing and quality against the ground truth), summary.md (the
# same in words, printed), logs/.
demo: build
	$(IBR) demo --out $(DEMO_OUT)
	@cat $(DEMO_OUT)/summary.md

# libFuzzer targets (tests/fuzz/) built with clang, ASan and UBSan in their
# own build directory, each run FUZZ_SECONDS on its corpus. The main build
# stays with the default compiler.
FUZZ_SECONDS ?= 30
fuzz:
	bash tools/install-deps.sh --fuzz
	cmake --preset fuzz
	cmake --build --preset fuzz -j $(JOBS)
	bash tests/fuzz/run.sh $(FUZZ_BUILD) $(FUZZ_SECONDS)

clean:
	rm -rf $(BUILD) $(TSAN_BUILD) $(FUZZ_BUILD)
