# Node firmware: host tests, sanitizers, sweep, fuzzing, host library and
# the STM32L072 cross-build. Everything is written under build/.
#
#   make check                 everything CI runs (see README.md)
#   make test                  host unit tests + frequency sweep + ctypes smoke check
#   make sanitize              unit tests + sweep under ASan/UBSan
#   make host-lib              build/host/libvlpfw.so (+ ctypes smoke: make pysmoke)
#   make fuzz FUZZ_SECONDS=60  libFuzzer, time split between the targets
#   make target                ELF + .bin for the STM32L072CZ, size check
#   make bench                 host time per configuration, JSON
#   make toolchain             install arm-none-eabi-gcc / clang if missing

SHELL := /bin/bash
.SHELLFLAGS := -o pipefail -ec
.DEFAULT_GOAL := test
.SUFFIXES:
.DELETE_ON_ERROR:

B := build
VECTORS ?= ../configs/wire_vectors_v1.json
PYTHON ?= $(firstword $(wildcard ../.venv/bin/python) python3)
FUZZ_SECONDS ?= 60
CLANG ?= clang
ARM ?= arm-none-eabi-
LORAMAC_NODE_DIR ?=

APP_SRC := $(sort $(wildcard src/app/*.c))
APP_HDR := $(wildcard src/app/*.h) src/board/board.h $(wildcard src/link/*.h)
HOST_SRC := src/board/host/board_host.c src/link/link.c src/link/link_host.c
HOSTLIB_SRC := src/hostlib/vlp_host.c
HOST_HDR := $(APP_HDR) src/board/host/board_host.h src/hostlib/vlp_host.h
TEST_SRC := $(sort $(wildcard test/*.c))
TEST_HDR := $(wildcard test/*.h)
INC := -Isrc/app -Isrc/board -Isrc/board/host -Isrc/link -Isrc/hostlib

WARN := -Wall -Wextra -Werror -Wpedantic -Wshadow -Wstrict-prototypes -Wmissing-prototypes \
        -Wconversion -Wcast-qual -Wformat=2 -Wundef
STD := -std=c11
# Test code is plain C11 too, but allowed the implicit conversions of its
# arithmetic (the code under test is built with the full set above).
TEST_WARN := -Wall -Wextra -Werror -Wpedantic -Wshadow
HOST_OPT := -O2 -g
SAN := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer

.PHONY: all check test unit sweep sanitize host-lib pysmoke fuzz fuzz-build target toolchain bench clean summary

all: test host-lib target

# ---- host unit tests -------------------------------------------------------
# The code under test and the tests are compiled separately so that the
# stricter warning set applies to the firmware sources.

FW_SRC := $(APP_SRC) $(HOST_SRC) $(HOSTLIB_SRC)
HOST_OBJ := $(patsubst %.c,$(B)/host/obj/%.o,$(FW_SRC))
ASAN_OBJ := $(patsubst %.c,$(B)/asan/obj/%.o,$(FW_SRC))

$(B)/host/obj/%.o: %.c $(HOST_HDR)
	@mkdir -p $(@D)
	$(CC) $(STD) $(WARN) $(HOST_OPT) $(INC) -c $< -o $@

$(B)/asan/obj/%.o: %.c $(HOST_HDR)
	@mkdir -p $(@D)
	$(CC) $(STD) $(WARN) -O1 -g $(SAN) $(INC) -c $< -o $@

$(B)/host/libfw.a: $(HOST_OBJ)
	rm -f $@ && $(AR) rcs $@ $^

$(B)/asan/libfw.a: $(ASAN_OBJ)
	rm -f $@ && $(AR) rcs $@ $^

$(B)/host/test_fw: $(TEST_SRC) $(TEST_HDR) $(B)/host/libfw.a
	$(CC) $(STD) $(TEST_WARN) $(HOST_OPT) $(INC) -Itest $(filter-out test/sweep.c,$(TEST_SRC)) $(B)/host/libfw.a -lm -o $@

$(B)/host/sweep: test/sweep.c $(B)/host/libfw.a
	$(CC) $(STD) $(TEST_WARN) $(HOST_OPT) $(INC) test/sweep.c $(B)/host/libfw.a -lm -o $@

$(B)/asan/test_fw: $(TEST_SRC) $(TEST_HDR) $(B)/asan/libfw.a
	$(CC) $(STD) $(TEST_WARN) -O1 -g $(SAN) $(INC) -Itest $(filter-out test/sweep.c,$(TEST_SRC)) $(B)/asan/libfw.a -lm -o $@

$(B)/asan/sweep: test/sweep.c $(B)/asan/libfw.a
	$(CC) $(STD) $(TEST_WARN) -O1 -g $(SAN) $(INC) test/sweep.c $(B)/asan/libfw.a -lm -o $@

unit: $(B)/host/test_fw | $(B)/logs/.d
	$(B)/host/test_fw $(VECTORS) | tee $(B)/logs/unit.log

sweep: $(B)/host/sweep | $(B)/logs/.d
	$(B)/host/sweep | tee $(B)/logs/sweep.log

test: unit sweep pysmoke

sanitize: $(B)/asan/test_fw $(B)/asan/sweep | $(B)/logs/.d
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  $(B)/asan/test_fw $(VECTORS) | tee $(B)/logs/unit-asan.log
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  $(B)/asan/sweep | tee $(B)/logs/sweep-asan.log

# ---- host shared library (ctypes) ------------------------------------------

host-lib: $(B)/host/libvlpfw.so

$(B)/host/libvlpfw.so: $(APP_SRC) $(HOST_SRC) $(HOSTLIB_SRC) $(HOST_HDR) | $(B)/host/.d
	$(CC) $(STD) $(WARN) -O2 -g -fPIC -shared -fvisibility=hidden $(INC) \
	  $(APP_SRC) $(HOST_SRC) $(HOSTLIB_SRC) -o $@

pysmoke: $(B)/host/libvlpfw.so | $(B)/logs/.d
	$(PYTHON) test/smoke_ctypes.py $(B)/host/libvlpfw.so $(VECTORS) | tee $(B)/logs/pysmoke.log

# ---- fuzzing (clang libFuzzer + ASan + UBSan) -------------------------------

FUZZ_TARGETS := fuzz_downlink fuzz_console
FUZZ_FLAGS := -std=c11 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all $(INC)

$(B)/fuzz/%: fuzz/%.c $(APP_SRC) $(HOST_SRC) $(HOST_HDR) | $(B)/fuzz/.d
	$(CLANG) $(FUZZ_FLAGS) -Wall -Wextra -Werror $< $(APP_SRC) $(HOST_SRC) -o $@

fuzz-build: $(addprefix $(B)/fuzz/,$(FUZZ_TARGETS))

# Seeds are generated from the vectors file at build time (never hand-copied).
$(B)/fuzz/corpus.stamp: fuzz/gen_corpus.py $(VECTORS) | $(B)/fuzz/.d
	$(PYTHON) fuzz/gen_corpus.py $(VECTORS) $(B)/fuzz
	touch $@

fuzz: fuzz-build $(B)/fuzz/corpus.stamp | $(B)/logs/.d
	@per=$$(( $(FUZZ_SECONDS) / $(words $(FUZZ_TARGETS)) )); [ $$per -ge 1 ] || per=1; \
	rm -f $(B)/logs/fuzz.log; \
	for t in $(FUZZ_TARGETS); do \
	  mkdir -p $(B)/fuzz/work-$$t; \
	  echo "fuzz: $$t for $$per s"; \
	  $(B)/fuzz/$$t -max_total_time=$$per -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
	    -artifact_prefix=$(B)/fuzz/crash-$$t- $(B)/fuzz/work-$$t $(B)/fuzz/seeds-$$t \
	    > $(B)/fuzz/$$t.log 2>&1 || { tail -40 $(B)/fuzz/$$t.log; echo "fuzz: $$t FOUND A BUG"; exit 1; }; \
	  execs=$$(sed -n 's/^stat::number_of_executed_units: *//p' $(B)/fuzz/$$t.log); \
	  echo "fuzz: $$t $$execs executions, 0 findings" | tee -a $(B)/logs/fuzz.log; \
	done; \
	echo "$(words $(FUZZ_TARGETS)) passed, 0 failed" | tee -a $(B)/logs/fuzz.log

# ---- cross-build for the STM32L072CZ ---------------------------------------

TARGET_CPU := -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft
TARGET_CFLAGS := $(STD) $(WARN) -Os -g3 $(TARGET_CPU) -ffunction-sections -fdata-sections -ffreestanding \
                 -fno-common -fstack-usage
# The light-driver and ADC files are used by every image; the bring-up
# files (startup, clock, tick, UART) only when no LoRaWAN stack owns the MCU.
PORT_LIGHT_SRC := src/board/stm32l072/light.c src/board/stm32l072/adc.c
PORT_MCU_SRC := src/board/stm32l072/startup.c src/board/stm32l072/system.c src/board/stm32l072/uart.c \
                src/board/stm32l072/board.c
TARGET_INC := -Isrc/app -Isrc/board -Isrc/board/stm32l072 -Isrc/link
ifeq ($(strip $(LORAMAC_NODE_DIR)),)
TARGET_NAME := vlp-node
TARGET_SRC := $(APP_SRC) src/main.c src/link/link.c $(PORT_LIGHT_SRC) $(PORT_MCU_SRC) src/link/link_none.c
LDSCRIPT := src/board/stm32l072/stm32l072cz.ld
TARGET_LINK := -T $(LDSCRIPT) -nostartfiles --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections
else
include src/link/loramac/loramac.mk
endif

target: $(B)/target/$(TARGET_NAME).bin
	@sh tools/mem_report.sh $(ARM)size $(B)/target/$(TARGET_NAME).elf 196608 20480

$(B)/target/$(TARGET_NAME).elf: $(TARGET_SRC) $(TARGET_EXTRA_OBJ) $(APP_HDR) $(wildcard src/board/stm32l072/*.h) \
                                 $(LDSCRIPT) | $(B)/target/.d
	$(ARM)gcc $(TARGET_CFLAGS) $(TARGET_INC) $(TARGET_SRC) $(TARGET_EXTRA_OBJ) $(TARGET_LINK) \
	  -Wl,-Map=$(B)/target/$(TARGET_NAME).map -Wl,--print-memory-usage -o $@

$(B)/target/$(TARGET_NAME).bin: $(B)/target/$(TARGET_NAME).elf
	$(ARM)objcopy -O binary $< $@

# ---- bench, toolchain, housekeeping ----------------------------------------

$(B)/host/bench_config: bench/bench_config.c $(B)/host/libfw.a
	$(CC) $(STD) $(TEST_WARN) -O2 $(INC) $< $(B)/host/libfw.a -o $@

bench: $(B)/host/bench_config
	$(B)/host/bench_config

toolchain:
	sh tools/ensure-toolchain.sh

# Everything CI needs, in one call; the last line sums the cases of all runners.
check: toolchain
	$(MAKE) --no-print-directory unit sweep sanitize pysmoke fuzz target
	@$(MAKE) --no-print-directory summary

summary:
	@awk '/^[0-9]+ passed, [0-9]+ failed$$/ {p += $$1; f += $$3} \
	     END {printf "firmware: %d passed, %d failed\n", p, f; exit (f != 0)}' \
	     $(B)/logs/unit.log $(B)/logs/sweep.log $(B)/logs/unit-asan.log $(B)/logs/sweep-asan.log \
	     $(B)/logs/pysmoke.log $(B)/logs/fuzz.log

%/.d:
	@mkdir -p $(@D) && touch $@

clean:
	rm -rf $(B)
