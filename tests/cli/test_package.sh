#!/usr/bin/env bash
# The Debian package of hexacu and hexhpc (mk/pkg.mk, scripts/package.sh, docs/install.md, docs/hexhpc.md).
#   tests/cli/test_package.sh BUILD        (make test) builds the native package (make package-native),
#                                          checks it, and checks `make install DESTDIR PREFIX` alone
#   tests/cli/test_package.sh --check DEB...  (make package) checks the given packages (amd64, arm64)
# Each package: dpkg-deb -I (name, architecture, Depends), dpkg-deb -c (binary, unit, sysusers, default
# geometry, docs, every docs/examples/ file under /etc/hexacu/ and declared a conffile), dpkg -x into a
# throwaway root: the binary's ELF machine, md5sums, the installed hexacu --help (an arm64 one under
# qemu-aarch64-static), the unit's settings and `systemd-analyze verify`, the installed geometry read back
# by hextool; the same for hexhpc (binary, --help, --check-config of the installed example, its unit
# verified, and its independence: the unit names hexacu only in Before=/After=, hexacu's unit names no
# hexhpc). Ends "package: N passed, M failed".
set -u
cd "$(dirname "$0")/../.." || exit 1
source tests/cli/lib.bash
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
native=$(dpkg --print-architecture)

# check_installed_config ROOT ARCH: the installed example configuration, checked by the installed hexacu
# (natively or under qemu-aarch64-static: run_installed; its files are named relative
# to the configuration's folder, so the copy in /etc/hexacu names the installed geometry, set and IERS
# file): exit 0, and the geometry, corrections, site and IERS file shown as checked.
check_installed_config() {
  local root=$1 arch=$2 out
  [ -f "$root/etc/hexacu/hexacu.conf" ] || { bad "docs/examples/hexacu.conf not installed as /etc/hexacu/hexacu.conf"; return; }
  ok
  out=$(run_installed "$arch" "$root/usr/bin/hexacu" --check-config "$root/etc/hexacu/hexacu.conf" 2>&1) && ok || bad "installed hexacu --check-config on the installed example: $out"
  for part in "^geometry" "^  geometry_file .*checked: parsed and built" "^corrections" "^  corrections_file .*checked: label" "^site" "^  iers_file .*checked: .* days"; do
    grep -qE "$part" <<<"$out" && ok || bad "installed --check-config shows no line '$part'"
  done
}

# check_installed_hpc_config ROOT ARCH: the installed hexhpc (natively or under qemu) checks the installed
# example: exit 0, the installed geometry parsed and built, the closing "valid for the HPC" line.
check_installed_hpc_config() {
  local root=$1 arch=$2 out
  out=$(run_installed "$arch" "$root/usr/bin/hexhpc" --check-config "$root/etc/hexacu/hexacu.conf" 2>&1) && ok || bad "installed hexhpc --check-config on the installed example: ${out:0:400}"
  for part in "^  geometry_file +$root/etc/hexacu/.*checked: parsed and built" "^  rt_priority " "^hexhpc: $root/etc/hexacu/hexacu.conf is valid for the HPC$"; do
    grep -qE "$part" <<<"$out" && ok || bad "installed hexhpc --check-config shows no line '$part'"
  done
}

# run_installed ARCH BIN ARGS...: the installed binary, natively or under qemu-aarch64-static.
run_installed() {
  local arch=$1; shift
  if [ "$arch" = "$native" ]; then "$@"; else timeout 60 bash scripts/aarch64.sh run "$@"; fi
}

check_deb() {
  local deb=$1
  local arch; arch=$(basename "$deb" .deb); arch=${arch##*_}
  local info; info=$(dpkg-deb -I "$deb" 2>&1)
  local field; field() { sed -n "s/^ $1: //p" <<<"$info"; }
  [ "$(field Package)" = hexacu ] && ok || bad "$deb: Package is '$(field Package)'"
  [ "$(field Architecture)" = "$arch" ] && ok || bad "$deb: Architecture '$(field Architecture)', the file name says $arch"
  local dep; dep=$(field Depends)
  # hexacu needs liberfa.so.1, libstdc++.so.6, libm.so.6 and libc.so.6 (readelf -d).
  for p in libc6 libstdc++6 liberfa1; do
    tr ',' '\n' <<<"$dep" | sed 's/^ *//; s/ .*//' | grep -qxF -- "$p" && ok || bad "$deb: Depends '$dep' lacks $p"
  done
  local list; list=$(dpkg-deb -c "$deb" | awk '{print $1, $NF}')
  local want
  for want in "-rwxr-xr-x ./usr/bin/hexacu" "-rw-r--r-- ./usr/lib/systemd/system/hexacu.service" \
              "-rw-r--r-- ./usr/lib/sysusers.d/hexacu.conf" "-rw-r--r-- ./usr/share/hexacu/default.geometry" \
              "-rw-r--r-- ./usr/share/doc/hexacu/hexacu.md" "-rw-r--r-- ./usr/share/doc/hexacu/install.md" \
              "-rwxr-xr-x ./usr/bin/hexhpc" "-rw-r--r-- ./usr/lib/systemd/system/hexhpc.service" \
              "-rw-r--r-- ./usr/lib/sysusers.d/hexhpc.conf" "-rw-r--r-- ./usr/share/doc/hexacu/hexhpc.md"; do
    grep -qxF -- "$want" <<<"$list" && ok || bad "$deb: no '$want' in dpkg-deb -c"
  done
  local root=$tmp/root-$arch ctl=$tmp/ctl-$arch
  rm -rf "$root" "$ctl"; mkdir -p "$root" "$ctl"
  dpkg -x "$deb" "$root" && dpkg-deb -e "$deb" "$ctl" && ok || { bad "$deb: dpkg -x / dpkg-deb -e failed"; return; }
  (cd "$root" && md5sum --quiet -c "$ctl/md5sums") >/dev/null 2>&1 && ok || bad "$deb: md5sums do not match the files"
  local f
  for f in docs/examples/*; do
    [ -f "$f" ] || continue
    cmp -s "$f" "$root/etc/hexacu/$(basename "$f")" && ok || bad "$deb: $f not installed as /etc/hexacu/$(basename "$f")"
    grep -qxF "/etc/hexacu/$(basename "$f")" "$ctl/conffiles" 2>/dev/null && ok || bad "$deb: /etc/hexacu/$(basename "$f") is not a conffile"
  done
  local machine b
  for b in hexacu hexhpc; do
    machine=$(readelf -h "$root/usr/bin/$b" | sed -n 's/^ *Machine: *//p')
    case "$arch:$machine" in amd64:*X86-64*|arm64:*AArch64*) ok;; *) bad "$deb: $b is '$machine' in the $arch package";; esac
  done
  local help; help=$(run_installed "$arch" "$root/usr/bin/hexacu" --help 2>&1); local rc=$?
  [ "$rc" -eq 0 ] && [[ "$help" == "usage: hexacu "* ]] && grep -q -- "--check-config FILE" <<<"$help" && ok || bad "$deb: installed hexacu --help: exit $rc, '${help:0:80}'"
  check_installed_config "$root" "$arch"
  check_unit "$root" "$root/usr/lib/systemd/system/hexacu.service" /usr/bin/hexacu "$deb"
  help=$(run_installed "$arch" "$root/usr/bin/hexhpc" --help 2>&1); rc=$?
  [ "$rc" -eq 0 ] && [[ "$help" == "usage: hexhpc "* ]] && grep -q -- "--check-config FILE" <<<"$help" && ok || bad "$deb: installed hexhpc --help: exit $rc, '${help:0:80}'"
  check_installed_hpc_config "$root" "$arch"
  check_hpc_unit "$root" "$root/usr/lib/systemd/system/hexhpc.service" /usr/bin/hexhpc "$deb"
  grep -qE '^u hexhpc ' "$root/usr/lib/sysusers.d/hexhpc.conf" && ok || bad "$deb: sysusers.d/hexhpc.conf creates no user hexhpc"
  # The installed default geometry is a geometry file hextool reads back to the same text.
  if build/hextool geometry --geometry "$root/usr/share/hexacu/default.geometry" > "$tmp/geom.txt" 2>"$tmp/geom.err" &&
     cmp -s "$tmp/geom.txt" "$root/usr/share/hexacu/default.geometry"; then ok
  else bad "$deb: the installed default.geometry does not read back through hextool geometry --geometry ($(head -c 200 "$tmp/geom.err"))"; fi
}

# unit_has UNIT WHAT LINE...: each LINE is a line of UNIT.
unit_has() {
  local unit=$1 what=$2 want; shift 2
  for want in "$@"; do grep -qxF -- "$want" "$unit" && ok || bad "$what: $(basename "$unit") lacks '$want'"; done
}

# check_unit ROOT UNIT BINARY WHAT: the service's settings, then systemd-analyze verify with ROOT as the
# root (the unit's ExecStart binary and paths resolved inside it); any warning fails it too.
check_unit() {
  local root=$1 unit=$2 bin=$3 what=$4
  unit_has "$unit" "$what" "ExecStart=$bin --config /etc/hexacu/hexacu.conf" "User=hexacu" "CPUSchedulingPolicy=fifo" \
    "CPUSchedulingPriority=80" "LimitRTPRIO=80" "LimitMEMLOCK=infinity" "Restart=on-failure" "WantedBy=multi-user.target"
  verify_unit "$root" "$unit" "$what"
}

# check_hpc_unit ROOT UNIT BINARY WHAT: hexhpc's service: its settings, systemd-analyze verify, and its
# independence from hexacu. Its unit may name hexacu.service only in an ordering (Before=/After=): no
# Requires=, Requisite=, BindsTo=, PartOf=, Upholds=, Wants= or Conflicts= (a failed or stopped hexacu
# must leave it running); hexacu.service beside it names no hexhpc (no PropagatesStopTo=, Conflicts=...).
check_hpc_unit() {
  local root=$1 unit=$2 bin=$3 what=$4
  unit_has "$unit" "$what" "ExecStart=$bin --config /etc/hexacu/hexacu.conf" "User=hexhpc" "LimitRTPRIO=98" \
    "LimitMEMLOCK=infinity" "Restart=always" "StartLimitIntervalSec=0" "Before=hexacu.service" "WantedBy=multi-user.target"
  local deps
  deps=$(grep -vE '^[[:space:]]*[#;]' "$unit" | grep -E '^[[:space:]]*[A-Za-z]+=' | grep -E '(=|[[:space:]])hexacu(\.service)?([[:space:]]|$)' | grep -vE '^[[:space:]]*(Before|After)=')
  [ -z "$deps" ] && ok || bad "$what: hexhpc.service depends on hexacu: $deps"
  deps=$(grep -vE '^[[:space:]]*[#;]' "$(dirname "$unit")/hexacu.service" | grep -E '^[[:space:]]*[A-Za-z]+=.*hexhpc')
  [ -z "$deps" ] && ok || bad "$what: hexacu.service names hexhpc: $deps"
  verify_unit "$root" "$unit" "$what"
}

# verify_unit ROOT UNIT WHAT: systemd-analyze verify with ROOT as the root (the unit's ExecStart binary
# and paths resolved inside it); any warning fails it too.
verify_unit() {
  local root=$1 unit=$2 what=$3
  if ! command -v systemd-analyze >/dev/null; then bad "systemd-analyze missing (make deps installs systemd: mk/pkg.deps)"; return; fi
  # The root gets systemd's own targets (sysinit.target, multi-user.target...), as a system with systemd has.
  mkdir -p "$root/usr/lib/systemd/system" && cp -n /lib/systemd/system/*.target "$root/usr/lib/systemd/system/"
  local out; out=$(SYSTEMD_LOG_LEVEL=notice systemd-analyze verify --root="$root" "${unit#"$root"}" 2>&1); local rc=$?
  [ "$rc" -eq 0 ] && [ -z "$out" ] && ok || bad "$what: systemd-analyze verify: exit $rc: $out"
}

if [ "${1:-}" = --check ]; then
  shift
  [ $# -gt 0 ] || { bad "--check needs .deb files"; finish package; exit; }
  for d in "$@"; do
    [ -f "$d" ] && ok || { bad "no package $d"; continue; }
    check_deb "$d"
  done
  finish package; exit
fi

build=${1:-build}
# make install alone, with PREFIX=/usr/local (not the package's /usr) and a stand-in examples folder: the paths follow PREFIX, every
# file of the examples folder lands in /etc/hexacu, the unit names the installed binary.
mkdir -p "$tmp/ex/sets" && printf '# example\n' > "$tmp/ex/a.conf" && printf 'x\n' > "$tmp/ex/b.set" && printf 'y\n' > "$tmp/ex/sets/c.corr"
if make --no-print-directory -s install DESTDIR="$tmp/dest" PREFIX=/usr/local EXAMPLES_DIR="$tmp/ex" >"$tmp/install.log" 2>&1; then ok
else bad "make install DESTDIR PREFIX failed: $(tail -n 5 "$tmp/install.log")"; fi
[ -x "$tmp/dest/usr/local/bin/hexacu" ] && ok || bad "make install: no /usr/local/bin/hexacu"
[ -x "$tmp/dest/usr/local/bin/hexhpc" ] && ok || bad "make install: no /usr/local/bin/hexhpc"
cmp -s "$tmp/ex/a.conf" "$tmp/dest/etc/hexacu/a.conf" && cmp -s "$tmp/ex/b.set" "$tmp/dest/etc/hexacu/b.set" && cmp -s "$tmp/ex/sets/c.corr" "$tmp/dest/etc/hexacu/sets/c.corr" && ok \
  || bad "make install: the examples are not in /etc/hexacu"
check_unit "$tmp/dest" "$tmp/dest/usr/local/lib/systemd/system/hexacu.service" /usr/local/bin/hexacu "make install PREFIX=/usr/local"
check_hpc_unit "$tmp/dest" "$tmp/dest/usr/local/lib/systemd/system/hexhpc.service" /usr/local/bin/hexhpc "make install PREFIX=/usr/local"

# The native package, as make package builds it.
rm -f build/pkg/hexacu_*_"$native".deb
if make --no-print-directory -s package-native >"$tmp/pkg.log" 2>&1; then ok; else bad "make package-native: $(tail -n 5 "$tmp/pkg.log")"; fi
grep '^package:' "$tmp/pkg.log"
debs=(build/pkg/hexacu_*_"$native".deb)
if [ -f "${debs[0]}" ]; then ok; check_deb "${debs[0]}"; else bad "no build/pkg/hexacu_*_$native.deb"; fi
finish package
