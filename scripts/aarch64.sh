#!/usr/bin/env bash
# The aarch64 target on an x86-64 machine (docs/performance.md):
#   scripts/aarch64.sh deps         arm64 multiarch, the cross compiler, the arm64 -dev packages and
#                                   qemu-user-static (make deps ARCH=aarch64 calls this); apt-get update
#                                   runs only when something is missing
#   scripts/aarch64.sh run PROG ARGS  one aarch64 program under qemu-aarch64-static
#   scripts/aarch64.sh determinism  default-scenario telemetry of build/hexsim against build/aarch64/hexsim,
#                                   both built from the same tree (-ffp-contract=off, the project's flags):
#                                   byte comparison, then numbers within 1e-9 relative (Az as a sky angle)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cross_pkgs=(g++-aarch64-linux-gnu libcpputest-dev:arm64 liberfa-dev:arm64 qemu-user-static)
export QEMU_LD_PREFIX=/usr/aarch64-linux-gnu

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
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" >/dev/null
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

compare_one() {  # LABEL AARCH64_PROGRAM
  qemu-aarch64-static "$2" run --telemetry "build/perf/telemetry_$1.csv" > "build/perf/summary_$1.txt"
  echo "determinism: $1 ($2 under $(qemu-aarch64-static --version | head -1 | sed 's/ (.*//'))"
  if cmp -s build/perf/telemetry_x86_64.csv "build/perf/telemetry_$1.csv"; then
    echo "  byte-identical to x86-64 ($(wc -l < build/perf/telemetry_x86_64.csv) lines)"
  else
    echo "  differs from x86-64 in $(diff build/perf/telemetry_x86_64.csv "build/perf/telemetry_$1.csv" | grep -c '^<') of $(wc -l < build/perf/telemetry_x86_64.csv) lines as printed"
  fi
  /usr/bin/python3 "$here/scripts/perf_csv_compare.py" build/perf/telemetry_x86_64.csv "build/perf/telemetry_$1.csv" 1e-9 | sed 's/^/  /' || true
}

# The aarch64 build is made from the same tree as the native one, just before the runs; the project's
# -ffp-contract=off keeps GCC from fusing a*b+c into multiply-adds on aarch64.
determinism() {
  cd "$here"
  make --no-print-directory -j2 build/hexsim >/dev/null
  make --no-print-directory -j2 ARCH=aarch64 build/aarch64/hexsim >/dev/null
  mkdir -p build/perf
  # Private copies: other builds in the same tree may relink build/hexsim while this runs.
  snapshot build/hexsim build/perf/hexsim.x86_64
  snapshot build/aarch64/hexsim build/perf/hexsim.aarch64
  build/perf/hexsim.x86_64 run --telemetry build/perf/telemetry_x86_64.csv > build/perf/summary_x86_64.txt
  echo "determinism: default scenario, x86-64 build/hexsim: $(wc -l < build/perf/telemetry_x86_64.csv) lines of telemetry"
  compare_one aarch64 build/perf/hexsim.aarch64
}

case "${1:-}" in
  deps) deps ;;
  run) shift; run "$@" ;;
  determinism) determinism ;;
  *) echo "usage: scripts/aarch64.sh deps | run PROG ARGS | determinism" >&2; exit 2 ;;
esac
