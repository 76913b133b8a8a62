# Performance and the target (issue 10): the allocation trap in hexsim, the full-tick distribution,
# the real-time check against cyclictest, the size / stack report, the aarch64 cross build under qemu.
# Docs: docs/performance.md. Packages: mk/perf.deps.

# hexsim: every C heap call goes through firmware/alloc_trap.cpp (operator new/delete are replaced
# there in any link), so an allocation inside an armed region aborts with a message.
PERF_WRAP := -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free
hexsim_LDLIBS += $(PERF_WRAP)

.PHONY: rt-compare rt-trace size-report stack-report ticks-report determinism-aarch64 perf-report

# RT_PAIRS pairs (default 6: an even number, so the loop and cyclictest each get each CPU equally often) of hexsim rt-check (the target's loop against the simulated nodes) and
# cyclictest -i 5000 at the same time, RT_SECONDS each (default 30), SCHED_FIFO RT_PRIORITY (80);
# RT_CONTROL=1: a second cyclictest in the loop's place (the machine's own spread of the ratio);
# table and PNG in $(BUILD)/perf/rt_compare/.
RT_SECONDS ?= 30
RT_PAIRS ?= 6
RT_PRIORITY ?= 80
rt-compare: $(BUILD)/hexsim
	@bash scripts/perf_rt_compare.sh $(BUILD) $(RT_SECONDS) $(RT_PAIRS) $(RT_PRIORITY)

# Where late wake-ups come from: perf's timer and scheduler trace of one rt-check / cyclictest pair,
# each wake-up split into timer, wakeup and run delay (root, linux-perf; docs/performance.md);
# RT_TRACE_CPU: the loop's CPU (default the last one); RT_PHASE_US: the loop's phase (hexsim rt-check --phase-us).
rt-trace: $(BUILD)/hexsim
	@bash scripts/perf_rt_trace.sh $(BUILD) $(RT_SECONDS) $(RT_PRIORITY) $(RT_TRACE_CPU)

# text / data / bss of hexacu for x86-64 and aarch64 (builds both), and what dominates the static data.
size-report:
	@bash scripts/perf_size.sh

# The largest stack frames (-fstack-usage) of the loop libraries and hexacu, in build/stack/.
stack-report:
	@bash scripts/perf_stack.sh

# Full-tick distribution over TICKS_HOURS simulated hours of the default scenario and track30, each
# replayed TICKS_REPEAT times (default 3) for every tick's minimum.
TICKS_HOURS ?= 1
ticks-report: $(BUILD)/hexsim
	@bash scripts/perf_ticks.sh $(BUILD) $(TICKS_HOURS)

# The one table without re-running the benchmarks (the last `make bench`'s build/perf/bench.json).
perf-report: $(BUILD)/hexsim
	@bash scripts/perf_report.sh $(BUILD) $(TICKS_HOURS) build/perf/bench.json

# Telemetry of x86-64 against aarch64 (qemu), the default scenario and track30: byte for byte and within 1e-9 relative.
determinism-aarch64:
	@bash scripts/aarch64.sh determinism

# hexacu's allocation trap wraps malloc, calloc, realloc and free (mk/can.mk).
