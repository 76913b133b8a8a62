#!/usr/bin/env bash
# ERFA's C sources for the bare-metal build (make mcu), from Debian's source package of the same
# version as the installed liberfa-dev, so the M7 and x86-64 run the same ERFA. `make deps` calls
# `scripts/mcu_erfa.sh fetch`: it unpacks them into build/mcu/erfa/ (once; apt checks the tarball's
# hash against the signed Sources index). The deb-src entries are derived from the machine's own deb
# entries of its release (any mirror it is set up with) in a private apt state under build/mcu/apt/:
# the system's apt configuration is not changed.
set -euo pipefail
cd "$(dirname "$0")/.."
dest=build/mcu/erfa
[ "${1:-}" = fetch ] || { echo "usage: scripts/mcu_erfa.sh fetch" >&2; exit 2; }
ver=$(dpkg-query -W -f='${source:Version}\n' "liberfa-dev:$(dpkg --print-architecture)" 2>/dev/null | head -n 1 || true)
[ -n "$ver" ] || { echo "mcu_erfa: liberfa-dev is not installed (make deps installs it first)" >&2; exit 1; }
if [ -f "$dest/VERSION" ] && [ "$(cat "$dest/VERSION")" = "$ver" ] && [ -f "$dest/src/erfa.h" ]; then exit 0; fi
apt=$PWD/build/mcu/apt
rm -rf "$apt" "$dest"; mkdir -p "$apt/lists/partial" "$apt/cache/archives/partial" "$apt/parts" "$apt/src"
codename=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
python3 - "$codename" "$apt/parts/src.list" <<'PY'
# deb -> deb-src for every entry of this release (suite CODENAME or CODENAME-*), one-line and deb822.
import glob, re, sys
code, out = sys.argv[1], sys.argv[2]
lines = []
def ours(suite): return suite == code or suite.startswith(code + "-")
for f in ["/etc/apt/sources.list"] + sorted(glob.glob("/etc/apt/sources.list.d/*.list")):
    try: text = open(f).read()
    except OSError: continue
    for l in text.splitlines():
        m = re.match(r"^deb\s+(\[[^]]*\]\s+)?(\S+)\s+(\S+)\s+(.+)$", l.strip())
        if m and ours(m.group(3)): lines.append(f"deb-src {m.group(1) or ''}{m.group(2)} {m.group(3)} {m.group(4)}")
for f in sorted(glob.glob("/etc/apt/sources.list.d/*.sources")):
    for stanza in open(f).read().split("\n\n"):
        kv = {}
        for l in stanza.splitlines():
            if ":" in l and not l.startswith((" ", "#")):
                k, v = l.split(":", 1); kv[k.strip()] = v.strip()
        if "deb" not in kv.get("Types", "").split(): continue
        for uri in kv.get("URIs", "").split():
            for suite in kv.get("Suites", "").split():
                if ours(suite):
                    signed = f"[signed-by={kv['Signed-By']}] " if kv.get("Signed-By", "").startswith("/") else ""
                    lines.append(f"deb-src {signed}{uri} {suite} {kv.get('Components', 'main')}")
if not lines: sys.exit(f"mcu_erfa: no deb entry for release '{code}' in /etc/apt to derive a deb-src entry from")
open(out, "w").write("\n".join(lines) + "\n")
PY
opts=(-o Dir::Etc::sourcelist="$apt/parts/src.list" -o Dir::Etc::sourceparts=/nonexistent
      -o Dir::State::Lists="$apt/lists" -o Dir::Cache="$apt/cache" -o APT::Sandbox::User=root)
apt-get "${opts[@]}" update -qq
(cd "$apt/src" && apt-get "${opts[@]}" source --download-only -qq "erfa=$ver")
orig=$(ls "$apt"/src/erfa_*.orig.tar.* | head -n 1)
mkdir -p "$dest" && tar -xf "$orig" -C "$dest" --strip-components=1
[ -f "$dest/src/erfa.h" ] && [ -f "$dest/LICENSE" ] || { echo "mcu_erfa: $orig has no src/erfa.h or LICENSE" >&2; exit 1; }
echo "$ver" >"$dest/VERSION"
rm -rf "$apt"
echo "mcu_erfa: ERFA $ver sources in $dest"
