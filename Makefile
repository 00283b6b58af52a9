# Thin wrapper over CMake: `make demo` runs the main job, `make test` the test
# suite. Both install the Debian packages they need first (tools/install-deps.sh).
BUILD ?= build
JOBS ?= $(shell nproc)
# CI sets CI=true: warnings become errors there.
WERROR ?= $(if $(CI),ON,OFF)
IBR := $(BUILD)/tools/ibr
DEMO_OUT ?= out/demo

.PHONY: all deps configure build test demo clean

all: build

deps:
	bash tools/install-deps.sh

configure: deps
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DIBR_WERROR=$(WERROR)

build: configure
	cmake --build $(BUILD) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

# Until the viewer lands, the demo builds the three built-in scenes and prints
# what they hold.
demo: build
	@for preset in corridor orbit rotation; do \
	  $(IBR) scene synth --preset $$preset --out $(DEMO_OUT)/$$preset --force && \
	  $(IBR) scene info $(DEMO_OUT)/$$preset --quick || exit 1; \
	done
	@echo "demo: scenes written under $(DEMO_OUT)/"

clean:
	rm -rf $(BUILD)
