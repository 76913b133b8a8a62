#!/usr/bin/env bash
# make stack-report: hexacu and the loop libraries rebuilt with -fstack-usage in build/stack/, then the
# largest frames (bytes, static = fixed size, dynamic = alloca/VLA) of the loop folders and hexacu.
set -euo pipefail
cd "$(dirname "$0")/.."
make --no-print-directory -j2 BUILD=build/stack OPT="-O2 -fstack-usage" build/stack/hexacu >/dev/null
n=${STACK_TOP:-15}
all=$(find build/stack/obj/kinematics build/stack/obj/corrections build/stack/obj/safety build/stack/obj/hal \
        build/stack/obj/firmware -name '*.su' -exec cat {} +)
echo "stack-report: $(printf '%s\n' "$all" | wc -l) functions of kinematics/ corrections/ safety/ hal/ firmware/ (-O2 -fstack-usage)"
echo "  dynamic or bounded frames: $(printf '%s\n' "$all" | awk -F'\t' '$3 != "static"' | wc -l)"
echo "  largest $n frames (bytes  qualifier  function):"
printf '%s\n' "$all" | sort -t$'\t' -k2,2nr | head -n "$n" |
  awk -F'\t' '{ f = $1; sub(/^.*\//, "", f); printf "  %7d  %-8s %s\n", $2, $3, f }'
