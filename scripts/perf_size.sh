#!/usr/bin/env bash
# make size-report: text / data / bss of hexacu for x86-64 and aarch64 (both built if needed), the
# largest static objects, and the sizes of the big firmware types (what a CorrectionBuffer would add).
# Goal (issue 10): data + bss <= 1 MiB (1048576 bytes) including the Protrack stack and telemetry.
set -euo pipefail
cd "$(dirname "$0")/.."
make --no-print-directory -j2 build/hexacu >/dev/null
have_cross=0
if command -v aarch64-linux-gnu-g++ >/dev/null; then
  make --no-print-directory -j2 ARCH=aarch64 build/aarch64/hexacu >/dev/null && have_cross=1
fi
report() {  # SIZE_TOOL BINARY LABEL
  read -r text data bss _ < <("$1" "$2" | tail -1)
  local static=$((data + bss))
  printf '%-8s %-22s text %8d  data %7d  bss %8d  data+bss %8d (%.1f %% of 1 MiB)\n' "$3" "$2" "$text" "$data" "$bss" \
    "$static" "$(awk -v s=$static 'BEGIN { print 100 * s / 1048576 }')"
}
echo "size-report: $(date -u +%FT%TZ), $(g++ --version | head -1)"
report size build/hexacu x86-64
[ $have_cross = 1 ] && report aarch64-linux-gnu-size build/aarch64/hexacu aarch64
echo "largest static objects of build/hexacu (bytes):"
nm -S --size-sort -C build/hexacu | grep -E '^[0-9a-f]+ [0-9a-f]+ [bBdD] ' | tail -6 |
  while read -r _ sz kind name; do printf '  %8d %s %s\n' "$((16#$sz))" "$kind" "$name"; done
mkdir -p build/perf
cat > build/perf/sizes.cpp <<'CPP'
#include <cstdio>
#include "corrections/correction_set.hpp"
#include "firmware/canopen/mount_network.hpp"
#include "firmware/controller.hpp"
int main() {
    std::printf("  fw::Controller %zu = ModeManager %zu (ProtrackStack %zu) + TelemetryRing %zu + Servo %zu + SafetyMonitor %zu + ...\n",
                sizeof(fw::Controller), sizeof(fw::ModeManager), sizeof(fw::ProtrackStack), sizeof(fw::TelemetryRing),
                sizeof(fw::Servo), sizeof(safety::SafetyMonitor));
    std::printf("  fw::canopen::MountNetwork %zu\n", sizeof(fw::canopen::MountNetwork));
    std::printf("  corr::CorrectionBuffer %zu = 2 x CorrectionSet %zu (InterpolationTable %zu)\n", sizeof(corr::CorrectionBuffer),
                sizeof(corr::CorrectionSet), sizeof(corr::InterpolationTable));
}
CPP
g++ -std=c++17 -O2 -I. -isystem /usr/include/eigen3 build/perf/sizes.cpp -o build/perf/sizes
echo "sizes of the big types (bytes, x86-64):"
build/perf/sizes
