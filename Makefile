# Hexapod mount controller: one Makefile for the libraries, the programs, the tests and the benches.
# Source lists are wildcards per folder, so adding a file to a folder needs no edit here.

ARCH    ?= $(shell uname -m)
ifeq ($(ARCH),aarch64)
ifneq ($(shell uname -m),aarch64)
# Cross build with Debian's g++-aarch64-linux-gnu and the arm64 multiarch -dev packages; tests run
# under qemu-aarch64-static (make deps ARCH=aarch64 installs all of it).
CXX     := aarch64-linux-gnu-g++
BUILD   ?= build/aarch64
CROSS   := aarch64
TEST_RUNNER := bash scripts/aarch64.sh run
endif
endif
BUILD   ?= build
CXX     ?= g++
ifeq ($(origin CXX),default)
CXX     := g++
endif
CXXSTD  := -std=c++17
OPT     ?= -O2
CPPFLAGS := -I. -isystem /usr/include/eigen3 -MMD -MP
WARN    := -Wall -Wextra -Werror
CXXFLAGS := $(CXXSTD) $(OPT) -g $(WARN) -ffp-contract=off
ifeq ($(ARCH),aarch64)
# -ffp-contract=off keeps GCC from fusing a*b+c; Eigen's NEON pmadd fuses on its own (vfmaq_f64)
# wherever __ARM_FEATURE_FMA is defined. Without it Eigen's products round as on x86-64 (SSE2), and
# the closed loop computes the same bits on both architectures (make determinism-aarch64).
CPPFLAGS += -U__ARM_FEATURE_FMA
endif
# The loop libraries: no exceptions, no RTTI (docs/architecture.md, layers).
FWFLAGS := -fno-exceptions -fno-rtti
LDLIBS  := -lerfa -lpthread

.DEFAULT_GOAL := all
.PHONY: all test unit test-asan bench deps clean sim fuzz

LIB_DIRS := kinematics corrections safety hal firmware
define lib_rule
$(1)_SRC := $$(foreach f,$$(shell find $(1) -name '*.cpp' 2>/dev/null),$$(if $$(filter main_%,$$(notdir $$(f))),,$$(f)))
$(1)_OBJ := $$(patsubst %.cpp,$(BUILD)/obj/%.o,$$($(1)_SRC))
$(BUILD)/lib/lib$(1).a: $$($(1)_OBJ)
	@mkdir -p $$(@D)
	@rm -f $$@
	ar rcs $$@ $$^
endef
$(foreach d,$(LIB_DIRS),$(eval $(call lib_rule,$(d))))

# Loop libraries get FWFLAGS; everything else compiles as ordinary host C++.
$(foreach d,$(LIB_DIRS),$(eval $(BUILD)/obj/$(d)/%.o: CXXFLAGS += $(FWFLAGS)))

# host-sim: library part (plant, simulated HAL, board) plus one folder per program.
HOSTSIM_SRC := $(wildcard host-sim/*.cpp host-sim/sim/*.cpp)
HOSTSIM_OBJ := $(patsubst %.cpp,$(BUILD)/obj/%.o,$(HOSTSIM_SRC))
$(BUILD)/lib/libhostsim.a: $(HOSTSIM_OBJ)
	@mkdir -p $(@D)
	@rm -f $@
	ar rcs $@ $^

# host-sim/pointing: the off-line pointing analysis (fit, Shepard, run file, simulated run), its own
# library, linked before libhostsim by the programs that use it (NAME_LIBS) and the unit tests.
POINTING_SRC := $(wildcard host-sim/pointing/*.cpp)
POINTING_OBJ := $(patsubst %.cpp,$(BUILD)/obj/%.o,$(POINTING_SRC))
POINTING_LIB := $(BUILD)/lib/libpointing.a
$(POINTING_LIB): $(POINTING_OBJ)
	@mkdir -p $(@D)
	@rm -f $@
	ar rcs $@ $^

# Link order: higher layers first. TARGET_LIBS: the loop libraries, all a target program may link.
TARGET_LIBS := $(BUILD)/lib/libfirmware.a $(BUILD)/lib/libsafety.a \
        $(BUILD)/lib/libcorrections.a $(BUILD)/lib/libhal.a $(BUILD)/lib/libkinematics.a
LIBS := $(BUILD)/lib/libhostsim.a $(TARGET_LIBS)
hextool_LIBS := $(POINTING_LIB) $(LIBS)
hexsim_LIBS := $(POINTING_LIB) $(LIBS)

# Programs: one folder each under host-sim/. Fragments in mk/*.mk may add programs (PROGRAMS +=),
# their libraries of this tree (NAME_LIBS, default all of LIBS), their extra libraries (NAME_LDLIBS),
# targets and test groups, so that a part owns its build lines.
PROGRAMS := hextool hexsim
-include $(wildcard mk/*.mk)
define prog_rule
$(1)_SRC ?= $$(wildcard host-sim/$(1)/*.cpp)
$(1)_OBJ := $$(patsubst %.cpp,$(BUILD)/obj/%.o,$$($(1)_SRC))
$(1)_LIBS ?= $(LIBS)
$(BUILD)/$(1): $$($(1)_OBJ) $$($(1)_LIBS)
	$(CXX) $(CXXFLAGS) -o $$@ $$($(1)_OBJ) $$($(1)_LIBS) $(LDLIBS) $$($(1)_LDLIBS)
endef
$(foreach p,$(PROGRAMS),$(eval $(call prog_rule,$(p))))

# Statically linked programs from the same objects (the initramfs of the SocketCAN test).
define static_rule
$(BUILD)/static/$(1): $$($(1)_OBJ) $$($(1)_LIBS)
	@mkdir -p $$(@D)
	$(CXX) $(CXXFLAGS) -static -o $$@ $$($(1)_OBJ) $$($(1)_LIBS) $(LDLIBS) $$($(1)_LDLIBS)
endef
$(foreach p,$(PROGRAMS),$(eval $(call static_rule,$(p))))

# Unit tests: every tests/**/*.cpp except the benches, in one CppUTest runner.
# malloc and friends are wrapped so that tests can count allocations (tests/support/alloc_counter).
TEST_SRC := $(filter-out tests/bench/%,$(shell find tests -name '*.cpp' 2>/dev/null))
TEST_OBJ := $(patsubst %.cpp,$(BUILD)/obj/%.o,$(TEST_SRC))
TEST_WRAP := -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free
$(BUILD)/obj/tests/%.o: CPPFLAGS += -include tests/support/prelude.hpp
$(BUILD)/tests/unit_tests: $(TEST_OBJ) $(POINTING_LIB) $(LIBS)
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS) -o $@ $(TEST_OBJ) $(POINTING_LIB) $(LIBS) -lCppUTest -lCppUTestExt $(LDLIBS) $(TEST_WRAP)

BENCH_SRC := $(wildcard tests/bench/*.cpp)
BENCH_OBJ := $(patsubst %.cpp,$(BUILD)/obj/%.o,$(BENCH_SRC))
$(BUILD)/bench/benchmarks: $(BENCH_OBJ) $(LIBS)
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS) -o $@ $(BENCH_OBJ) $(LIBS) -lbenchmark $(LDLIBS)

$(BUILD)/obj/%.o: %.cpp
	@mkdir -p $(@D)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c -o $@ $<

all: $(addprefix $(BUILD)/,$(PROGRAMS)) $(BUILD)/tests/unit_tests

deps:
	@ARCH=$(ARCH) bash scripts/deps.sh

# TEST_MACHINE names the machine in tests/expected-skips (the skips allowed there).
TEST_MACHINE := $(if $(CROSS),$(ARCH)-on-$(shell uname -m),$(shell uname -m))
test: deps
	@$(MAKE) --no-print-directory all
	@TEST_RUNNER="$(TEST_RUNNER)" TEST_MACHINE="$(TEST_MACHINE)" bash tests/run.sh $(BUILD)

# The unit tests alone (the CppUTest runner, no command-line or fuzz groups): the fast inner loop.
unit: deps
	@$(MAKE) --no-print-directory $(BUILD)/tests/unit_tests
	@$(TEST_RUNNER) $(BUILD)/tests/unit_tests

# Kinematics tests under AddressSanitizer and UBSan, in their own build tree.
test-asan: deps
	@$(MAKE) --no-print-directory BUILD=build/asan OPT="-O1 -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all" \
	  TEST_SRC="tests/main.cpp tests/support/alloc_counter.cpp firmware/alloc_trap.cpp $(wildcard tests/kinematics/*.cpp)" \
	  LIBS=build/asan/lib/libkinematics.a build/asan/tests/unit_tests
	ASAN_OPTIONS=detect_leaks=0 build/asan/tests/unit_tests -g Kin -g Sky

# Every benchmark once, then the one table of the whole system (scripts/perf_report.sh: the benchmark
# medians, the full tick over BENCH_HOURS simulated hours (default 1), instructions per tick, hexsim's
# speed-up).
BENCH_HOURS ?= 1
bench: deps
	@$(MAKE) --no-print-directory $(BUILD)/bench/benchmarks $(BUILD)/hexsim
	@mkdir -p build/perf
	$(BUILD)/bench/benchmarks --benchmark_min_time=0.2 --benchmark_out=build/perf/bench.json --benchmark_out_format=json
	@bash scripts/perf_report.sh $(BUILD) $(BENCH_HOURS) build/perf/bench.json

# libFuzzer targets (tests/fuzz/*.cc) with clang: FUZZ_RUNS executions each (default 1e6).
fuzz: deps
	@bash scripts/fuzz.sh

sim: deps
	@$(MAKE) --no-print-directory $(BUILD)/hexsim $(BUILD)/hextool
	$(BUILD)/hexsim run

clean:
	rm -rf build

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)
