# The bare-metal Cortex-M7 image (docs/mcu.md): the loop libraries, ERFA (Debian's source package,
# scripts/mcu_erfa.sh), the simulation library's nodes and plant, and the mps2-an500 board (mcu/board/),
# built with Debian's arm-none-eabi GCC and newlib, run processor-in-the-loop under qemu-system-arm.
# Packages: mk/mcu.deps.
.PHONY: mcu mcu-image mcu-full mcu-erfa-check mcu-normal-objects mcu-erfa-lib
MCU_BUILD := build/mcu
MCU_CXX := arm-none-eabi-g++
MCU_CC := arm-none-eabi-gcc
MCU_ARCH := -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb
# The loop's rules hold here too: no exceptions, no RTTI, no contraction of a*b+c (the M7's VFMA would
# round differently from x86-64's separate multiply and add).
# newlib-nano: its printf has no floating conversions unless linked in (-u _printf_float, not done: the
# loop's float text is textio/number.hpp's, which allocates nothing), so no _dtoa_r/_Balloc is linked.
MCU_LIBC := --specs=nano.specs
MCU_COMMON := $(MCU_ARCH) $(MCU_LIBC) -O2 -g -ffp-contract=off -ffunction-sections -fdata-sections
MCU_CXXFLAGS := -std=c++17 $(MCU_COMMON) -Wall -Wextra -Werror -fno-exceptions -fno-rtti
MCU_CPPFLAGS := -I. -isystem /usr/include/eigen3 -isystem $(MCU_BUILD)/erfa/src -MMD -MP
# MCU_MAP: the memory map the image links into (mcu/ld/NAME.ld): mps2_an500 (runs under QEMU) or
# stm32h7 (an STM32H7-class part's banks: links, is not run). MCU_SMALL_RAM=1 (the default with stm32h7)
# builds with HEX_SMALL_RAM: telemetry ring 64 records, IT up to 37 x 16 x 7 nodes, simulated CAN
# receive queues of 64 frames (docs/mcu.md); `make mcu MCU_SMALL_RAM=1` runs that build under QEMU.
MCU_MAP ?= mps2_an500
MCU_SMALL_RAM ?= $(if $(filter stm32h7,$(MCU_MAP)),1,0)
# Objects per setting (build/mcu/obj, build/mcu/small/obj), the image per map beside them.
MCU_VAR := $(MCU_BUILD)$(if $(filter 1,$(MCU_SMALL_RAM)),/small)
MCU_OUT := $(MCU_VAR)$(if $(filter-out mps2_an500,$(MCU_MAP)),/$(MCU_MAP))

# The POSIX board files of the Linux target stay out; the rest of the loop libraries go in.
MCU_POSIX := hal/socketcan.cpp hal/posix_clock.cpp hal/tcp_server.cpp hal/text_file.cpp \
        firmware/acu_program.cpp firmware/alloc_trap.cpp firmware/event_log_posix.cpp firmware/corr_loader.cpp \
        firmware/rt_thread.cpp firmware/log_writer.cpp firmware/iers_file.cpp
MCU_LOOP_SRC := $(filter-out $(MCU_POSIX),$(foreach d,$(LIB_DIRS),$($(d)_SRC)))
# The closed loop's part of the simulation library: the lock-step board, CANopen nodes, bus, plant, wind,
# the scenario parser and the run with its summary.
MCU_SIM_SRC := $(addprefix host-sim/sim/,sim_board.cpp can_nodes.cpp hpc_node.cpp sim_can_bus.cpp sim_clock.cpp sim_hal.cpp \
        jack_plant.cpp jack_mechanics.cpp wind.cpp scenario.cpp run.cpp)
MCU_BOARD_SRC := $(wildcard mcu/board/*.cpp) $(wildcard mcu/pil/*.cpp)
MCU_ASM_SRC := $(wildcard mcu/pil/*.S)
MCU_ERFA_SRC := $(filter-out %/t_erfa_c.c %/t_erfa_c_extra.c %/erfaversion.c,$(wildcard $(MCU_BUILD)/erfa/src/*.c))
MCU_CXX_SRC := $(MCU_LOOP_SRC) $(MCU_SIM_SRC) $(MCU_BOARD_SRC)
MCU_NORMAL_OBJ := $(patsubst %.cpp,$(MCU_BUILD)/obj/%.o,$(MCU_CXX_SRC))
ifeq ($(MCU_SMALL_RAM),1)
# The small-RAM build compiles again only what HEX_SMALL_RAM changes: an object whose source and headers
# (the dependency file of its normal build, brought up to date first by mcu-image) never mention
# HEX_SMALL_RAM is the same object in both builds, and the small image links the normal one.
MCU_SIZED := $(shell grep -rlF HEX_SMALL_RAM --include='*.cpp' --include='*.hpp' --include='*.h' $(LIB_DIRS) host-sim mcu textio 2>/dev/null)
MCU_SAME := $(if $(MCU_SIZED),$(shell cd $(MCU_BUILD)/obj 2>/dev/null && grep -rLF $(addprefix -e ,$(MCU_SIZED)) --include='*.d' . | sed 's|^\./||; s|\.d$$|.cpp|'))
MCU_OBJ := $(foreach f,$(MCU_CXX_SRC),$(if $(filter $(f),$(MCU_SAME)),$(MCU_BUILD)/obj,$(MCU_VAR)/obj)/$(f:.cpp=.o))
else
MCU_OBJ := $(MCU_NORMAL_OBJ)
endif
MCU_OBJ += $(patsubst %.S,$(MCU_VAR)/obj/%.o,$(MCU_ASM_SRC))
MCU_ERFA_OBJ := $(patsubst $(MCU_BUILD)/erfa/src/%.c,$(MCU_BUILD)/erfa-obj/%.o,$(MCU_ERFA_SRC))
# The heap trap (mcu/board/heap_trap.cpp) and the per-tick counters (mcu/pil/main.cpp) by --wrap.
MCU_WRAP := -Wl,--wrap=_malloc_r,--wrap=_free_r,--wrap=_realloc_r,--wrap=_calloc_r,--wrap=_sbrk_r \
        -Wl,--wrap=_ZN2fw10Controller7runTickEm,--wrap=_ZN3sim8SimBoard4stepEv
MCU_LDFLAGS := $(MCU_ARCH) $(MCU_LIBC) -nostartfiles --specs=rdimon.specs -Wl,--gc-sections -Wl,-L,mcu/ld \
        -Wl,-T,mcu/ld/$(MCU_MAP).ld -Wl,-Map,$(MCU_OUT)/mcu.map $(MCU_WRAP)
MCU_ELF := $(MCU_OUT)/mcu.elf

$(MCU_BUILD)/obj/%.o: %.cpp
	@mkdir -p $(@D)
	$(MCU_CXX) $(MCU_CPPFLAGS) $(MCU_CXXFLAGS) -c -o $@ $<
$(MCU_BUILD)/small/obj/%.o: %.cpp
	@mkdir -p $(@D)
	$(MCU_CXX) $(MCU_CPPFLAGS) -DHEX_SMALL_RAM=1 $(MCU_CXXFLAGS) -c -o $@ $<
$(MCU_VAR)/obj/%.o: %.S
	@mkdir -p $(@D)
	$(MCU_CC) $(MCU_ARCH) -I. -c -o $@ $<
$(MCU_BUILD)/erfa-obj/%.o: $(MCU_BUILD)/erfa/src/%.c
	@mkdir -p $(@D)
	$(MCU_CC) $(MCU_COMMON) -c -o $@ $<
# make deps builds it (scripts/deps.sh): the third-party library the image links, as liberfa-dev is the host's.
mcu-erfa-lib: $(MCU_BUILD)/liberfa.a
$(MCU_BUILD)/liberfa.a: $(MCU_ERFA_OBJ)
	@[ -n "$^" ] || { echo "mcu: no ERFA sources in $(MCU_BUILD)/erfa/src (make deps fetches them: scripts/mcu_erfa.sh fetch)" >&2; exit 1; }
	@rm -f $@
	arm-none-eabi-ar rcs $@ $^
$(MCU_ELF): $(MCU_OBJ) $(MCU_BUILD)/liberfa.a $(wildcard mcu/ld/*.ld) host-sim/scenarios/track30.scn
	@mkdir -p $(@D)
	$(MCU_CXX) $(MCU_LDFLAGS) -o $@ $(MCU_OBJ) $(MCU_BUILD)/liberfa.a -lm
	arm-none-eabi-size $@

# ERFA's own validation (its t_erfa_c.c, every function against reference values) on the M7, with the
# board (tests/cli/test_mcu.sh runs it).
MCU_ERFA_CHECK := $(MCU_BUILD)/erfa_check.elf
MCU_BOARD_OBJ := $(patsubst %.cpp,$(MCU_VAR)/obj/%.o,$(wildcard mcu/board/*.cpp))
$(MCU_BUILD)/erfa-test/t_erfa_c.o: $(MCU_BUILD)/erfa/src/t_erfa_c.c
	@mkdir -p $(@D)
	$(MCU_CC) $(MCU_COMMON) -I$(MCU_BUILD)/erfa/src -c -o $@ $<
$(MCU_ERFA_CHECK): $(MCU_BUILD)/erfa-test/t_erfa_c.o $(MCU_BOARD_OBJ) $(MCU_BUILD)/liberfa.a
	$(MCU_CXX) $(subst $(MCU_OUT)/mcu.map,$(MCU_BUILD)/erfa_check.map,$(MCU_LDFLAGS)) -o $@ $^ -lm
mcu-erfa-check: $(MCU_ERFA_CHECK)

# MCU_ARGS: the image's command line (mcu/pil/main.cpp); the run writes telemetry into $(MCU_OUT)/run/
# (build/mcu/run/ by default).
MCU_ARGS ?=
ifeq ($(MCU_SMALL_RAM),1)
ifneq ($(MCU_NORMAL_DONE),1)
# The normal objects first (their dependency files decide what the small build shares), then the image.
mcu-image:
	@$(MAKE) --no-print-directory MCU_SMALL_RAM=0 MCU_MAP=mps2_an500 mcu-normal-objects
	@$(MAKE) --no-print-directory MCU_NORMAL_DONE=1 mcu-image
else
mcu-image: $(MCU_ELF)
endif
else
mcu-image: $(MCU_ELF)
endif
mcu-normal-objects: $(MCU_NORMAL_OBJ)
mcu: deps
	@$(MAKE) --no-print-directory mcu-image
	bash scripts/mcu_run.sh $(MCU_ELF) --out $(MCU_OUT)/run $(MCU_ARGS)
# Both scenarios in full, compared with x86-64's hexsim run at every record (scripts/mcu_compare.py).
mcu-full: deps
	@$(MAKE) --no-print-directory mcu-image $(BUILD)/hexsim
	bash tests/cli/test_mcu.sh $(BUILD) --full

-include $(shell find $(MCU_BUILD) -path '*/obj/*' -name '*.d' 2>/dev/null)
