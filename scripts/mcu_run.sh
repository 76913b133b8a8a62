#!/usr/bin/env bash
# Runs the Cortex-M7 image under qemu-system-arm's mps2-an500 with semihosting (console, host files,
# exit status) and -icount shift=0,sleep=off (one instruction per virtual ns: the SysTick counts instructions).
# Usage: scripts/mcu_run.sh IMAGE.elf [ARGS...]; MCU_TIMEOUT (s, default 1800) bounds the wall time.
# Exit status: the image's (124 when the bound ends it).
set -uo pipefail
elf=${1:?usage: scripts/mcu_run.sh IMAGE.elf [ARGS...]}; shift
for a in "$@"; do [ "$a" = --out ] && out=1; done
[ -n "${out:-}" ] && { prev=""; for a in "$@"; do [ "$prev" = --out ] && mkdir -p "$a"; prev=$a; done; }
exec timeout "${MCU_TIMEOUT:-1800}" qemu-system-arm -M mps2-an500 -nographic -monitor none -serial none \
  -icount shift=0,sleep=off -semihosting-config enable=on,target=native -kernel "$elf" -append "$*"
