#!/usr/bin/env bash
# The libFuzzer targets tests/fuzz/*.cc, built with clang (ASan + UBSan) against the loop libraries,
# which are compiled for it by the Makefile into build/fuzz/ (same sources and flags, clang instead of
# g++, dependency-tracked: an edit rebuilds only what it touches). Seed corpora: tests/fuzz/corpus/NAME/.
#   scripts/fuzz.sh                 make fuzz: every target for FUZZ_RUNS executions (default 1000000)
#                                   from a corpus that grows in build/fuzz/corpus_NAME/; one line each
#   scripts/fuzz.sh --group NAME    make test: target NAME replays its seed corpus, then fuzzes for
#                                   FUZZ_SECONDS (default 5 s) from a fresh copy of it (-seed=FUZZ_SEED,
#                                   default 1); ends "NAME: N passed, M failed" (two checks: the seeds,
#                                   the timed pass). A failing input is kept as build/fuzz/NAME-crash-*.
set -euo pipefail
cd "$(dirname "$0")/.."
out=build/fuzz
mkdir -p "$out"
san="-fsanitize=address,undefined -fno-sanitize-recover=all"
libs="$out/lib/libfirmware.a $out/lib/libsafety.a $out/lib/libcorrections.a $out/lib/libhal.a $out/lib/libkinematics.a"
command -v clang++ >/dev/null || { echo "fuzz: clang++ missing (make deps installs clang)" >&2; exit 2; }

build() {  # NAME: the loop libraries (once, incremental) and the target
  local name=$1
  # The caller's make (if any) passes no job server to this script: two jobs of our own.
  if ! env -u MAKEFLAGS -u MFLAGS make -j2 --no-print-directory BUILD="$out" CXX=clang++ WARN="-Wall -Wextra" \
      OPT="-O1 $san -fsanitize=fuzzer-no-link" $libs >"$out/build.log" 2>&1; then
    tail -n 30 "$out/build.log"; return 1
  fi
  local bin=$out/$name src=tests/fuzz/$name.cc
  if [ ! -x "$bin" ] || [ -n "$(find $libs "$src" -newer "$bin" 2>/dev/null)" ] \
     || [ -n "$(find kinematics corrections hal firmware safety host-sim -name '*.hpp' -newer "$bin" 2>/dev/null | head -n 1)" ]; then
    # -fno-rtti as the loop libraries (a polymorphic class here would need their typeinfo).
    clang++ -std=c++17 -O1 -g $san -fsanitize=fuzzer -fno-rtti -ffp-contract=off -I. -isystem /usr/include/eigen3 \
      "$src" $libs -lerfa -lpthread -o "$bin.tmp" >"$out/$name.build.log" 2>&1 \
      || { tail -n 30 "$out/$name.build.log"; return 1; }
    mv "$bin.tmp" "$bin"
  fi
}

group() {  # NAME: the make test pass
  local name=$1 secs=${FUZZ_SECONDS:-5} pass=0 failed=0
  local seeds=tests/fuzz/corpus/$name
  if ! build "$name"; then echo "$name: build failed"; echo "$name: 0 passed, 1 failed"; return 1; fi
  local n; n=$(find "$seeds" -type f 2>/dev/null | wc -l)
  if [ "$n" -eq 0 ]; then
    echo "$name: no seed corpus in $seeds"; failed=$((failed+1))
  elif "$out/$name" -runs=0 -artifact_prefix="$out/$name-crash-" "$seeds" >"$out/$name.seeds.log" 2>&1; then
    echo "$name: seed corpus, $n inputs: clean"; pass=$((pass+1))
  else
    echo "FAIL: $name: a seed input fails:"; grep -E "invariant failed|ERROR|SUMMARY|#[0-9]+ 0x.* in |Test unit written" "$out/$name.seeds.log" | head -n 12
    failed=$((failed+1))
  fi
  local work=$out/run_$name
  rm -rf "$work"; mkdir -p "$work"
  [ "$n" -gt 0 ] && cp "$seeds"/* "$work"/
  if "$out/$name" -max_total_time="$secs" -seed="${FUZZ_SEED:-1}" -max_len=8192 -rss_limit_mb=2048 \
       -artifact_prefix="$out/$name-crash-" "$work" >"$out/$name.log" 2>&1; then
    local runs; runs=$(grep -oE '^#[0-9]+' "$out/$name.log" | tail -n 1 | tr -d '#')
    echo "$name: $secs s of fuzzing, ${runs:-?} executions: clean"; pass=$((pass+1))
  else
    echo "FAIL: $name: fuzzing found a failing input (log $out/$name.log):"
    grep -E "invariant failed|ERROR|SUMMARY|#[0-9]+ 0x.* in |Test unit written" "$out/$name.log" | head -n 12
    failed=$((failed+1))
  fi
  echo "$name: $pass passed, $failed failed"
  [ "$failed" -eq 0 ]
}

all() {  # make fuzz
  local runs=${FUZZ_RUNS:-1000000} status=0 t name corpus
  for t in tests/fuzz/*.cc; do
    [ -f "$t" ] || continue
    name=$(basename "$t" .cc)
    build "$name" || { echo "fuzz $name: build failed"; status=1; continue; }
    corpus="$out/corpus_$name"; mkdir -p "$corpus"
    [ -d "tests/fuzz/corpus/$name" ] && cp -n tests/fuzz/corpus/"$name"/* "$corpus"/ 2>/dev/null || true
    if "$out/$name" -runs="$runs" -max_len=8192 -artifact_prefix="$out/$name-crash-" "$corpus" > "$out/$name.log" 2>&1; then
      echo "fuzz $name: $runs runs, clean ($(grep -oE 'exec/s: [0-9]+' "$out/$name.log" | tail -n1))"
    else
      echo "fuzz $name: FAILED, see $out/$name.log"; status=1
    fi
  done
  return $status
}

case "${1:-}" in
  --group) group "$2" ;;
  "") all ;;
  *) echo "usage: scripts/fuzz.sh [--group NAME]" >&2; exit 2 ;;
esac
