# SPDX-License-Identifier: Apache-2.0
# The front door. `make demo` runs the main job, `make test` runs every test.
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := build

BUILD      ?= build
REL        := $(BUILD)/release
ASAN       := $(BUILD)/asan
FUZZB      := $(BUILD)/fuzz
JOBS       ?= $(shell nproc)
GEN        := $(shell command -v ninja >/dev/null 2>&1 && echo Ninja || echo "Unix Makefiles")
FUZZ_SECONDS ?= 600
export CYCLONEDDS_URI := file://$(CURDIR)/scripts/cyclonedds-loopback.xml

.PHONY: setup build asan test test-unit test-asan test-fuzz test-vm demo bench lint fuzz firmware flash firmware-test clean docs

setup:
	@./scripts/setup.sh

$(REL)/build.ninja $(REL)/Makefile:
	@cmake -S . -B $(REL) -G "$(GEN)" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null

build: setup $(REL)/build.ninja
	@cmake --build $(REL) -j $(JOBS)

asan: setup
	@cmake -S . -B $(ASAN) -G "$(GEN)" -DCMAKE_BUILD_TYPE=Debug -DCDLI_SANITIZE=ON -DCDLI_BENCH=OFF >/dev/null
	@cmake --build $(ASAN) -j $(JOBS)

# Every test: unit/integration (release), the same under ASan+UBSan, a bounded fuzz run,
# the generated-docs check, and SocketCAN for real inside a qemu VM.
test: build asan
	@./scripts/run-tests.sh

test-unit: build
	@ctest --test-dir $(REL) --output-on-failure -j $(JOBS)

test-asan: asan
	@ctest --test-dir $(ASAN) --output-on-failure -j $(JOBS)

test-vm: build
	@./scripts/vm/socketcan-vm.sh $(REL)

fuzz: setup
	@CC=clang CXX=clang++ cmake -S . -B $(FUZZB) -G "$(GEN)" -DCDLI_FUZZ=ON -DCDLI_BENCH=OFF >/dev/null
	@cmake --build $(FUZZB) -j $(JOBS) --target fuzz_frame_decoder
	@./scripts/fuzz.sh $(FUZZB) $(FUZZ_SECONDS)

demo: build
	@./scripts/demo.sh $(REL)

bench: build
	@./scripts/bench.sh $(REL)

# Regenerate docs/protocol.md and docs/cdli.dbc from the protocol table in common/.
docs: build
	@$(REL)/host/cdli-can gen-doc > docs/protocol.md
	@$(REL)/host/cdli-can gen-dbc > docs/cdli.dbc
	@echo "docs: wrote docs/protocol.md and docs/cdli.dbc"

lint: build
	@./scripts/lint.sh $(REL)

# The reel firmware (separate ARM CMake trees, build/arm-*): ELF, BIN, HEX, map file and size report.
BOARD ?= stm32g474
firmware: setup
	@./scripts/firmware/build.sh $(BOARD) $(BUILD)
	@if [ "$(BOARD)" = stm32g474 ]; then \
	  cat $(BUILD)/arm-stm32g474/cdli-reel-stm32g474.size.txt; \
	  ./scripts/firmware/check-budgets.sh $(BUILD)/arm-stm32g474/cdli-reel-stm32g474.elf; \
	  ls -1 $(BUILD)/arm-stm32g474/cdli-reel-stm32g474.{elf,bin,hex,map}; fi

# Flashes over SWD with openocd (target/stm32g4x.cfg) or FLASH_TOOL=st-flash; needs the board.
flash: firmware
	@./scripts/firmware/flash.sh $(BUILD)/arm-$(BOARD)/cdli-reel-$(BOARD).elf $${FLASH_TOOL:-openocd}

# Every ARM check: budgets, no-heap, stack, the FWTEST cases on Cortex-M4F under QEMU, instruction counts.
firmware-test: setup
	@./scripts/firmware/test-arm.sh $(BUILD)

clean:
	@rm -rf $(BUILD)
