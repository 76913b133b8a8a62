#!/usr/bin/env bash
# The aarch64 target on an x86-64 machine (docs/performance.md):
#   scripts/aarch64.sh deps         arm64 multiarch, the cross compiler, the arm64 -dev packages and
#                                   qemu-user-static (make deps ARCH=aarch64 calls this); apt-get update
#                                   runs only when something is missing
#   scripts/aarch64.sh run PROG ARGS  one aarch64 program under qemu-aarch64-static
#   scripts/aarch64.sh determinism  telemetry of build/hexsim against build/aarch64/hexsim, both built
#                                   from the same tree with the project's flags: the default scenario
#                                   (the goal) and track30 (tracking, through Debian's ERFA); byte
#                                   comparison, then numbers within 1e-9 relative (Az as a sky angle)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cross_pkgs=(g++-aarch64-linux-gnu libcpputest-dev:arm64 liberfa-dev:arm64 qemu-user-static)
# The cross toolchain's sysroot (libc6-arm64-cross); its loader must find its own libc first. Without
# LD_LIBRARY_PATH=/lib (the sysroot's lib, as the guest sees it) the loader searches
# /lib/aarch64-linux-gnu first, which qemu takes from the host's arm64 multiarch libc6 when the sysroot
# has no such folder; that libc is a different build (2.36-9+deb12u15 from bookworm-security against
# the cross 2.36-8), and a loader and libc of two builds hang in the first pthread_create or fork.
export QEMU_LD_PREFIX=/usr/aarch64-linux-gnu
export QEMU_SET_ENV=LD_LIBRARY_PATH=/lib

installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }

deps() {
  local sudo=""; [ "$(id -u)" -eq 0 ] || sudo=sudo
  local missing=()
  for p in "${cross_pkgs[@]}"; do installed "$p" || missing+=("$p"); done
  [ ${#missing[@]} -eq 0 ] && return 0
  if ! dpkg --print-foreign-architectures | grep -qx arm64; then
    echo "aarch64: dpkg --add-architecture arm64"
    $sudo dpkg --add-architecture arm64
  fi
  echo "aarch64: installing ${missing[*]}"
  $sudo apt-get -o DPkg::Lock::Timeout=600 update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get -o DPkg::Lock::Timeout=600 install -y -qq "${missing[@]}" >/dev/null
}

run() {
  command -v qemu-aarch64-static >/dev/null || { echo "aarch64: qemu-aarch64-static missing (make deps ARCH=aarch64)" >&2; exit 2; }
  exec qemu-aarch64-static "$@"
}

snapshot() {  # SRC DST: copy a program, retrying while a concurrent link holds it
  local k
  for k in 1 2 3 4 5 6 7 8 9 10; do
    cp "$1" "$2.tmp" 2>/dev/null && [ -x "$2.tmp" ] && mv "$2.tmp" "$2" && return 0
    sleep 3
  done
  echo "aarch64: cannot copy $1" >&2; exit 1
}

compare_one() {  # SCENARIO_NAME SCENARIO_ARGS...: x86-64 against aarch64 (qemu), telemetry in build/perf
  local name=$1; shift
  local x=build/perf/telemetry_${name}_x86_64.csv a=build/perf/telemetry_${name}_aarch64.csv
  build/perf/hexsim.x86_64 run "$@" --telemetry "$x" > "build/perf/summary_${name}_x86_64.txt"
  qemu-aarch64-static build/perf/hexsim.aarch64 run "$@" --telemetry "$a" > "build/perf/summary_${name}_aarch64.txt"
  echo "determinism: $name scenario, $(($(wc -l < "$x") - 1)) telemetry rows, x86-64 against aarch64 ($(qemu-aarch64-static --version | head -1 | sed 's/ (.*//'))"
  if cmp -s "$x" "$a"; then
    echo "  byte-identical"
  else
    echo "  differs in $(diff "$x" "$a" | grep -c '^<') lines as printed"
  fi
  /usr/bin/python3 "$here/scripts/perf_csv_compare.py" "$x" "$a" 1e-9 | sed 's/^/  /' || true
}

# The aarch64 build is made from the same tree as the native one, just before the runs: the project's
# -ffp-contract=off keeps GCC from fusing a*b+c, and -U__ARM_FEATURE_FMA (aarch64 only) keeps Eigen's
# NEON products from fusing; the default scenario is then the same bits on both (docs/performance.md).
determinism() {
  cd "$here"
  make --no-print-directory -j2 build/hexsim >/dev/null
  make --no-print-directory -j2 ARCH=aarch64 build/aarch64/hexsim >/dev/null
  mkdir -p build/perf
  # Private copies: other builds in the same tree may relink build/hexsim while this runs.
  snapshot build/hexsim build/perf/hexsim.x86_64
  snapshot build/aarch64/hexsim build/perf/hexsim.aarch64
  compare_one default
  compare_one track30 --scenario host-sim/scenarios/track30.scn
}

case "${1:-}" in
  deps) deps ;;
  run) shift; run "$@" ;;
  determinism) determinism ;;
  *) echo "usage: scripts/aarch64.sh deps | run PROG ARGS | determinism" >&2; exit 2 ;;
esac
