# The independent safety level (issue 20): build/hexhpc, the HPC's own program (docs/safety.md,
# "Two levels"). It links the loop libraries it uses and no simulation; its cycle cost: hexhpc --bench.
PROGRAMS += hexhpc
hexhpc_SRC := firmware/main_hexhpc.cpp
hexhpc_LIBS = $(BUILD)/lib/libfirmware.a $(BUILD)/lib/libsafety.a $(BUILD)/lib/libhal.a $(BUILD)/lib/libkinematics.a
hexhpc_LDLIBS := -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free
