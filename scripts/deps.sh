#!/usr/bin/env bash
# Installs the Debian packages the build and the tests need, only those missing.
# apt-get update runs only when something is missing (a fresh machine has empty lists).
# A package counts as installed only for the machine's own architecture (or as Architecture: all):
# after `make deps ARCH=aarch64` the arm64 twin (liberfa-dev:arm64) does not stand in for the native one.
set -euo pipefail
# python3-erfa: tests/cli/test_sky.sh; clang (libFuzzer, ASan): the fuzz groups of make test (scripts/fuzz.sh).
pkgs=(g++ make libeigen3-dev cpputest liberfa-dev libbenchmark-dev python3-matplotlib python3-numpy python3-erfa
      clang file xz-utils)
# Parts add their own packages in mk/*.deps (one package a line, '#' comments).
for f in "$(dirname "$0")"/../mk/*.deps; do
  [ -f "$f" ] || continue
  while read -r p _; do [ -n "$p" ] && [ "${p#\#}" = "$p" ] && pkgs+=("$p"); done < "$f"
done
# A cross build for aarch64 has its own packages (arm64 multiarch): scripts/aarch64.sh.
if [ "${ARCH:-}" = "aarch64" ] && [ "$(uname -m)" != "aarch64" ] && [ -f "$(dirname "$0")/aarch64.sh" ]; then
  bash "$(dirname "$0")/aarch64.sh" deps
fi
native=$(dpkg --print-architecture)
installed_native() {  # PKG: installed for the native architecture or as an Architecture: all package
  local s; s=$(dpkg-query -W -f='${Status} ${Architecture}\n' "$1:$native" "$1:all" 2>/dev/null || true)
  grep -qE "^install ok installed ($native|all)$" <<<"$s"
}
missing=()
for p in "${pkgs[@]}"; do
  installed_native "$p" || missing+=("$p:$native")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "deps: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
  # Another install holding dpkg's lock is waited for (up to 10 min), not taken as a failure.
  $SUDO apt-get -o DPkg::Lock::Timeout=600 update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get -o DPkg::Lock::Timeout=600 install -y -qq "${missing[@]}" >/dev/null
fi
# ERFA's C sources for the bare-metal build (make mcu): Debian's source package of the installed liberfa-dev.
bash "$(dirname "$0")/mcu_erfa.sh" fetch
# ...built for the Cortex-M7 once (build/mcu/liberfa.a, the M7's twin of liberfa-dev; a no-op when current).
cd "$(dirname "$0")/.."
env -u MAKEFLAGS -u MFLAGS make -j2 --no-print-directory mcu-erfa-lib >build/mcu/erfa-build.log 2>&1 \
  || { tail -n 20 build/mcu/erfa-build.log; echo "deps: building ERFA for the M7 failed (build/mcu/erfa-build.log)" >&2; exit 1; }
