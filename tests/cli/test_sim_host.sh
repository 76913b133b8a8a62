#!/usr/bin/env bash
# hexsim run's telemetry does not depend on the host's speed (docs/sim.md, --timings): the default
# scenario run as usual and run with every read of CLOCK_MONOTONIC 2 ms later than the one before (an
# LD_PRELOAD clock_gettime: a host on which every task takes over 2 ms, deterministically, no load
# needed) give the same bytes. Positive control: with --timings (the real CPU timer) the same slowed
# clock reaches the scheduler (servo over 2 ms) and the overrun watchdog raises faults.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat >"$tmp/slow_clock.cpp" <<'CPP'
#include <dlfcn.h>
#include <time.h>
// Every CLOCK_MONOTONIC read 2 ms after the previous one (on top of the real clock).
extern "C" int clock_gettime(clockid_t id, struct timespec* ts) {
    using Fn = int (*)(clockid_t, struct timespec*);
    static Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "clock_gettime"));
    static long long reads = 0;
    const int rc = real(id, ts);
    if (rc == 0 && id == CLOCK_MONOTONIC) {
        const long long ns = ts->tv_nsec + (++reads * 2000000LL) % 1000000000LL;
        ts->tv_sec += (reads * 2000000LL) / 1000000000LL + ns / 1000000000LL;
        ts->tv_nsec = ns % 1000000000LL;
    }
    return rc;
}
CPP
if ! "${CXX:-g++}" -shared -fPIC -O1 -o "$tmp/slow_clock.so" "$tmp/slow_clock.cpp" -ldl 2>"$tmp/cc.err"; then
  bad "the slowed clock did not build: $(head -n 3 "$tmp/cc.err")"; finish sim_host; exit
fi
slow() { LD_PRELOAD="$tmp/slow_clock.so" "$@"; }

"$build/hexsim" run --telemetry "$tmp/normal.csv" >"$tmp/normal.out" 2>&1 && ok || bad "hexsim run: $(tail -n 3 "$tmp/normal.out")"
slow "$build/hexsim" run --telemetry "$tmp/slow.csv" >"$tmp/slow.out" 2>&1 && ok || bad "hexsim run on the slowed clock: $(tail -n 3 "$tmp/slow.out")"
a=$(sha256sum <"$tmp/normal.csv" | cut -c1-64); b=$(sha256sum <"$tmp/slow.csv" | cut -c1-64)
[ -s "$tmp/normal.csv" ] && [ "$a" = "$b" ] && ok || bad "the telemetry differs on a slow host: sha256 $a, slowed $b"
[ "$a" = "$b" ] && echo "sim_host: default scenario telemetry sha256 $a, the same on the slowed clock"

# Positive control: the slowed clock does reach the task timer when the real one is asked for.
printf 'at 0 stow\nafter 1 end\n' >"$tmp/short.scn"
slow "$build/hexsim" run --timings --scenario "$tmp/short.scn" --telemetry "$tmp/timed.csv" >"$tmp/timed.out" 2>&1
servo=$(awk -F, 'NR > 1 && $NF > m { m = $NF } END { print m + 0 }' "$tmp/timed.csv")
faulted=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "faults") c = i } NR > 1 && c && $c != 0 { n++ } END { print n + 0 }' "$tmp/timed.csv")
[ "$servo" -ge 2000000 ] && [ "$faulted" -gt 0 ] && ok || bad "--timings on the slowed clock: servo max $servo ns, $faulted records with faults (wanted >= 2 ms and the watchdog)"
finish sim_host
