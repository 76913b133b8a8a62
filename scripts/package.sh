#!/usr/bin/env bash
# scripts/package.sh DEBARCH HEXACU: the Debian package of hexacu for DEBARCH (amd64, arm64) from the
# binary HEXACU and the hexhpc beside it (the same build folder), built with dpkg-deb into
# build/pkg/hexacu_VERSION_DEBARCH.deb (make package).
# Contents: `make install DESTDIR=... PREFIX=/usr` (mk/pkg.mk). Depends: dpkg-shlibdeps on the native
# binary; a cross-built binary takes the native line after its NEEDED sonames are checked to be the same
# (the same Debian release builds both, so the same packages and versions provide them).
# VERSION (environment) overrides the version from git: 0~gitCOUNT.HASH.
set -euo pipefail
cd "$(dirname "$0")/.."
arch=${1:?DEBARCH}; bin=${2:?HEXACU binary}
[ -x "$bin" ] || { echo "package: no binary $bin" >&2; exit 2; }
hpc=$(dirname "$bin")/hexhpc
[ -x "$hpc" ] || { echo "package: no binary $hpc" >&2; exit 2; }
native=$(dpkg --print-architecture)
version=${VERSION:-0~git$(git rev-list --count HEAD 2>/dev/null || echo 0).$(git rev-parse --short HEAD 2>/dev/null || echo none)}
work=build/pkg/$arch
stage=$work/debian/hexacu
rm -rf "$work"; mkdir -p "$stage/DEBIAN"
: > "$work/debian/control"  # dpkg-shlibdeps reads it; the real control file is DEBIAN/control below
MAKEFLAGS= MFLAGS= make --no-print-directory -s install DESTDIR="$(pwd)/$stage" PREFIX=/usr SYSCONFDIR=/etc INSTALL_HEXACU="$bin" INSTALL_HEXHPC="$hpc" >/dev/null
case "$arch" in
  "$native") strip_tool=strip ;;
  arm64) strip_tool=aarch64-linux-gnu-strip ;;
  *) echo "package: no strip for $arch" >&2; exit 2 ;;
esac
"$strip_tool" --strip-unneeded "$stage/usr/bin/hexacu" "$stage/usr/bin/hexhpc"
# The ELF machine must be the package's architecture.
for b in hexacu hexhpc; do
  machine=$(readelf -h "$stage/usr/bin/$b" | sed -n 's/^ *Machine: *//p')
  case "$arch:$machine" in
    amd64:*X86-64*|arm64:*AArch64*) ;;
    *) echo "package: $b is '$machine', not $arch" >&2; exit 2 ;;
  esac
done
# The shared libraries both programs need (one sorted list).
needed() { for f in "$@"; do readelf -d "$f" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'; done | sort -u; }
if [ "$arch" = "$native" ]; then
  depends=$(cd "$work" && dpkg-shlibdeps -O -e debian/hexacu/usr/bin/hexacu -e debian/hexacu/usr/bin/hexhpc 2>/dev/null | sed -n 's/^shlibs:Depends=//p')
  [ -n "$depends" ] || { echo "package: dpkg-shlibdeps gave no Depends" >&2; exit 2; }
  printf '%s\n' "$depends" > build/pkg/depends.$native
  needed "$stage/usr/bin/hexacu" "$stage/usr/bin/hexhpc" > build/pkg/needed.$native
else
  [ -f build/pkg/depends.$native ] || { echo "package: build the $native package first (its Depends line)" >&2; exit 2; }
  if ! diff <(needed "$stage/usr/bin/hexacu" "$stage/usr/bin/hexhpc") build/pkg/needed.$native >/dev/null; then
    echo "package: the $arch binaries need other libraries than the $native ones:" >&2
    diff <(needed "$stage/usr/bin/hexacu" "$stage/usr/bin/hexhpc") build/pkg/needed.$native >&2 || true
    exit 2
  fi
  depends=$(cat build/pkg/depends.$native)
fi
rm -f "$work/debian/control"
find "$stage" -path "$stage/DEBIAN" -prune -o -type f -printf '%P\n' | sort | while read -r f; do
  (cd "$stage" && md5sum "$f"); done > "$stage/DEBIAN/md5sums"
(cd "$stage" && find etc -type f -printf '/%p\n' 2>/dev/null | sort) > "$stage/DEBIAN/conffiles"
[ -s "$stage/DEBIAN/conffiles" ] || rm -f "$stage/DEBIAN/conffiles"
size=$(du -sk --exclude=DEBIAN "$stage" | cut -f1)
sed -e "s|@VERSION@|$version|" -e "s|@ARCH@|$arch|" -e "s|@DEPENDS@|$depends|" -e "s|@SIZE@|$size|" \
  packaging/control.in > "$stage/DEBIAN/control"
install -m 0755 packaging/postinst packaging/prerm packaging/postrm "$stage/DEBIAN/"
out=build/pkg/hexacu_${version}_${arch}.deb
rm -f build/pkg/hexacu_*_"$arch".deb
dpkg-deb --root-owner-group -Zxz --build "$stage" "$out" >/dev/null
echo "package: $out ($(du -k "$out" | cut -f1) KiB), Depends: $depends"
