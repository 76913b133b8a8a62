#!/usr/bin/env bash
# Installs the Debian packages the build and the tests need, only those missing.
# apt-get update runs only when something is missing (a fresh machine has empty lists).
set -euo pipefail
pkgs=(g++ make libeigen3-dev cpputest liberfa-dev libbenchmark-dev python3-matplotlib python3-numpy)
# Parts add their own packages in mk/*.deps (one package a line, '#' comments).
for f in "$(dirname "$0")"/../mk/*.deps; do
  [ -f "$f" ] || continue
  while read -r p _; do [ -n "$p" ] && [ "${p#\#}" = "$p" ] && pkgs+=("$p"); done < "$f"
done
# A cross build for aarch64 has its own packages (arm64 multiarch): scripts/aarch64.sh.
if [ "${ARCH:-}" = "aarch64" ] && [ "$(uname -m)" != "aarch64" ] && [ -f "$(dirname "$0")/aarch64.sh" ]; then
  bash "$(dirname "$0")/aarch64.sh" deps
fi
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "deps: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi
