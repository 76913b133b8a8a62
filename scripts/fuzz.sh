#!/usr/bin/env bash
# make fuzz: builds every libFuzzer target tests/fuzz/*.cc with clang (ASan + UBSan) against the loop
# libraries' sources and runs each for FUZZ_RUNS executions (default 1000000) from a seed corpus in
# tests/fuzz/corpus/<name>/ when there is one. Prints one line per target: name, runs, result.
set -euo pipefail
runs=${FUZZ_RUNS:-1000000}
out=build/fuzz
mkdir -p "$out"
command -v clang++ >/dev/null || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq clang >/dev/null; }
dirs=$(for d in kinematics corrections hal firmware safety; do if [ -d $d ]; then echo $d; fi; done)
srcs=$(find $dirs -name '*.cpp' ! -name 'main_*' ! -name 'alloc_trap.cpp' | sort)
srcs="$srcs host-sim/sim/sim_can_bus.cpp"  # the in-process bus the CAN decoders are driven over
status=0
for t in tests/fuzz/*.cc; do
  [ -f "$t" ] || continue
  name=$(basename "$t" .cc)
  clang++ -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -I. -isystem /usr/include/eigen3 \
    "$t" $srcs -lerfa -lpthread -o "$out/$name"
  corpus="$out/corpus_$name"; mkdir -p "$corpus"
  [ -d "tests/fuzz/corpus/$name" ] && cp -n tests/fuzz/corpus/"$name"/* "$corpus"/ 2>/dev/null || true
  if "$out/$name" -runs="$runs" -max_len=8192 "$corpus" > "$out/$name.log" 2>&1; then
    echo "fuzz $name: $runs runs, clean ($(grep -oE 'exec/s: [0-9]+' "$out/$name.log" | tail -n1))"
  else
    echo "fuzz $name: FAILED, see $out/$name.log"; status=1
  fi
done
exit $status
