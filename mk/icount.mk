# The per-tick instruction count (issue 25, docs/benchmarks.md "Instructions per tick"): a Valgrind
# tool of ours, host-sim/icount/icount.c, built against Debian's valgrind package (mk/perf.deps: its tool
# headers and static libcoregrind/libvex), and hexsim's fw::Controller::runTick wrapped so that
# HEXSIM_ICOUNT=FILE histograms each tick's count (host-sim/hexsim/tick_icount.cpp).
hexsim_LDLIBS += -Wl,--wrap=_ZN2fw10Controller7runTickEj

VG_LIBDIR := /usr/lib/x86_64-linux-gnu/valgrind
ICOUNT_DIR := $(BUILD)/icount
ICOUNT_TOOL := $(ICOUNT_DIR)/icount-amd64-linux
# Valgrind's own flags for tools (its Makefile.tool.am): no PIE, no builtins, a fixed load address.
ICOUNT_CFLAGS := -O2 -g -m64 -fno-strict-aliasing -fno-builtin -fno-stack-protector -fno-pie -fno-PIC -Wall \
        -I/usr/include/valgrind -DVGA_amd64=1 -DVGO_linux=1 -DVGP_amd64_linux=1 -DVGPV_amd64_linux_vanilla=1
ICOUNT_LDFLAGS := -static -nodefaultlibs -nostartfiles -u _start -Wl,--build-id=none -Wl,-Ttext-segment=0x58000000 -no-pie

$(ICOUNT_TOOL): host-sim/icount/icount.c host-sim/icount/icount.h
	@mkdir -p $(@D)
	gcc $(ICOUNT_CFLAGS) -c -o $(ICOUNT_DIR)/icount.o $<
	gcc -o $@ $(ICOUNT_DIR)/icount.o $(ICOUNT_LDFLAGS) $(VG_LIBDIR)/libcoregrind-amd64-linux.a $(VG_LIBDIR)/libvex-amd64-linux.a -lgcc
	@# VALGRIND_LIB=$(ICOUNT_DIR): the launcher finds the tool there, and the core's preload beside it.
	ln -sf /usr/libexec/valgrind/vgpreload_core-amd64-linux.so /usr/libexec/valgrind/default.supp $(ICOUNT_DIR)/

.PHONY: icount-report
# The distribution of instructions per tick over every scenario and `hexsim faults --seed 1`.
icount-report: $(BUILD)/hexsim $(ICOUNT_TOOL)
	@bash scripts/icount_ticks.sh $(BUILD)
