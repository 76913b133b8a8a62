#!/usr/bin/env bash
# Every host-side file parser through its program, against the files a user (or an attacker) can name:
# /dev/zero, a directory, a FIFO, a 100 MB file, NUL bytes, a duplicate key, a whole-file error. Each is
# refused within 20 s (a reader that does not check would hang on /dev/zero or the FIFO) with exit 2 and
# exactly one stderr line naming the reason (FILE:LINE where the error is in the text). Parsers:
# correction sets (hextool corrections check), scenarios (hexsim run --scenario), geometry (hextool
# geometry --file), pointing runs (hextool pointing fit), pointing error models (hexsim pointing-run
# --errors), the hexacu configuration (hexacu --config). Scenario files have no keys: no duplicate-key
# case; instead a scenario command refused by the controller at run time (exit 1, FILE:LINE, reason).
# Arg: build dir.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for b in hextool hexsim hexacu; do [ -x "$build/$b" ] || { bad "$build/$b not built"; finish files; exit; }; done

mkdir "$tmp/dir"
mkfifo "$tmp/fifo"
truncate -s 100000000 "$tmp/big"   # 100 MB (sparse)

# refused WHAT WANT CMD...: exit 2 within 20 s, one stderr line containing WANT.
refused() {
  local what=$1 want=$2; shift 2
  local err rc n
  err=$(timeout 20 "$@" 2>&1 >/dev/null); rc=$?
  n=$(printf '%s' "$err" | grep -c .)
  if [ "$rc" -eq 2 ] && [ "$n" -eq 1 ] && grep -qF -- "$want" <<<"$err"; then ok
  else bad "$what: exit $rc (wanted 2), $n stderr lines, wanted one with '$want': $err"; fi
}
# each_bad_file NAME CMD-PREFIX...: the four files no parser may read, each as the last argument...
# (the command is given with the placeholder @ where the file goes).
each_bad_file() {
  local name=$1; shift
  local f args a
  for f in /dev/zero "$tmp/dir" "$tmp/fifo" "$tmp/big"; do
    args=()
    for a in "$@"; do [ "$a" = @ ] && args+=("$f") || args+=("$a"); done
    case $f in
      /dev/zero) want="a character device, not a regular file" ;;
      */dir)     want="a directory, not a regular file" ;;
      */fifo)    want="a FIFO, not a regular file" ;;
      */big)     want="file of 100000000 bytes is over the" ;;
    esac
    refused "$name $(basename "$f")" "$want" "${args[@]}"
  done
}
# with_nul IN OUT LINE: IN with a NUL byte put at the start of line LINE.
with_nul() { python3 -c "import sys; l=open(sys.argv[1],'rb').read().split(b'\n'); l[int(sys.argv[3])-1]=b'\0'+l[int(sys.argv[3])-1]; open(sys.argv[2],'wb').write(b'\n'.join(l))" "$1" "$2" "$3"; }

# --- correction sets --------------------------------------------------------------------------------
python3 - "$tmp/set.corr" <<'PYEOF'
import sys
L = (["begin corrections 1", "label test set", "begin pitch"] +
     [f"jack {i} 4.5 1.7 0 0 0 0 0 0 0 0 0 0" for i in range(1, 7)] + ["end pitch", "begin thermal"] +
     [f"sensors {i} 0.5 2.5 4.5" for i in range(1, 7)] + ["end thermal", "begin rotation"] +
     [f"beta_ref_deg {i} 10" for i in range(1, 7)] + ["end rotation", "begin it", "az_deg 0 90 200", "el_deg 30 60",
     "hexpol_deg 0"] + [f"node {a} {e} 1 0 0" for a in (1, 2, 3) for e in (1, 2)] + ["end it", "end corrections"])
open(sys.argv[1], "w").write("\n".join(L) + "\n")
PYEOF
expect_exit 0 "a valid correction set" "$build/hextool" corrections check "$tmp/set.corr"
each_bad_file "corrections" "$build/hextool" corrections check @
with_nul "$tmp/set.corr" "$tmp/nul.corr" 4
refused "corrections NUL" "$tmp/nul.corr:4: NUL byte at column 1" "$build/hextool" corrections check "$tmp/nul.corr"
sed 's/^label test set$/label a\nlabel b/' "$tmp/set.corr" >"$tmp/dup.corr"
refused "corrections duplicate key" "$tmp/dup.corr:3: duplicate key 'label'" "$build/hextool" corrections check "$tmp/dup.corr"
head -n 20 "$tmp/set.corr" >"$tmp/cut.corr"
refused "corrections truncated (names the last line)" "$tmp/cut.corr:20: truncated at the end of the file" "$build/hextool" corrections check "$tmp/cut.corr"

# --- scenarios --------------------------------------------------------------------------------------
sc=(run --telemetry "$tmp/t.csv" --scenario)
each_bad_file "scenario" "$build/hexsim" "${sc[@]}" @
with_nul host-sim/scenarios/default.scn "$tmp/nul.scn" 3
refused "scenario NUL" "$tmp/nul.scn:3: NUL byte at column 1" "$build/hexsim" "${sc[@]}" "$tmp/nul.scn"
printf 'at 0 stow\n# no end\n' >"$tmp/noend.scn"
refused "scenario whole-file error (names the last line)" "$tmp/noend.scn:2: missing 'end'" "$build/hexsim" "${sc[@]}" "$tmp/noend.scn"

# A command the ICD accepts but the controller refuses during the run: exit 1, FILE:LINE and the reason.
printf '# a star that never rises above 30 deg at Mauna Loa\nat 0 track radec 1 -80 hexpol 0\nafter 1 end\n' >"$tmp/refused.scn"
err=$(timeout 60 "$build/hexsim" "${sc[@]}" "$tmp/refused.scn" 2>&1 >/dev/null); rc=$?
[ "$rc" -eq 1 ] && [ "$err" = "hexsim: $tmp/refused.scn:2: 'track radec 1 -80 hexpol 0' refused: elevation below the 30 deg limit" ] && ok ||
  bad "scenario command refused at run time: exit $rc (wanted 1), stderr: $err"
printf 'at 0 preset 10 20 0\nafter 1 end\n' >"$tmp/range.scn"
refused "scenario El 20 (the ICD's range)" "$tmp/range.scn:1: PRESET el 20 deg is outside 30..90 deg" "$build/hexsim" "${sc[@]}" "$tmp/range.scn"

# --- geometry ---------------------------------------------------------------------------------------
"$build/hextool" geometry >"$tmp/g.geom"
expect_exit 0 "a valid geometry" "$build/hextool" geometry --file "$tmp/g.geom"
each_bad_file "geometry" "$build/hextool" geometry --file @
with_nul "$tmp/g.geom" "$tmp/nul.geom" 5
refused "geometry NUL" "$tmp/nul.geom:5: NUL byte at column 1" "$build/hextool" geometry --file "$tmp/nul.geom"
{ cat "$tmp/g.geom"; echo "leg_range 2.5 7.0"; } >"$tmp/dup.geom"
refused "geometry duplicate leg_range" "$tmp/dup.geom:30: duplicate key (first on line 26): 'leg_range'" "$build/hextool" geometry --file "$tmp/dup.geom"
grep -v '^rotation_point' "$tmp/g.geom" >"$tmp/norp.geom"
refused "geometry whole-file error (names the last line)" "$tmp/norp.geom:28: missing rotation_point" "$build/hextool" geometry --file "$tmp/norp.geom"

# --- pointing runs ----------------------------------------------------------------------------------
printf '# gamma_deg=0\n# site=test\nutc,star,ra_h,dec_deg,az_deg,el_deg,hexpol_deg,dx_arcsec,dy_arcsec\n2026-01-01T00:00:00Z,s1,1,2,10,45,0,1,2\n' >"$tmp/run.csv"
each_bad_file "pointing run" "$build/hextool" pointing fit @
with_nul "$tmp/run.csv" "$tmp/nul.csv" 4
refused "pointing run NUL" "$tmp/nul.csv:4: NUL byte at column 1" "$build/hextool" pointing fit "$tmp/nul.csv"
sed 's/^# site=test$/# site=test\n# site=other/' "$tmp/run.csv" >"$tmp/dup.csv"
refused "pointing run duplicate header key" "$tmp/dup.csv:3: header key 'site' given twice" "$build/hextool" pointing fit "$tmp/dup.csv"
head -n 3 "$tmp/run.csv" >"$tmp/norows.csv"
refused "pointing run whole-file error (names the last line)" "$tmp/norows.csv:3: no rows" "$build/hextool" pointing fit "$tmp/norows.csv"

# --- pointing error models --------------------------------------------------------------------------
printf 'north_arcmin 1\ncone_tilt_arcmin 2\n' >"$tmp/e.errors"
pr=(pointing-run --out "$tmp/out.csv" --errors)
each_bad_file "errors file" "$build/hexsim" "${pr[@]}" @
with_nul "$tmp/e.errors" "$tmp/nul.errors" 2
refused "errors file NUL" "$tmp/nul.errors:2: NUL byte at column 1" "$build/hexsim" "${pr[@]}" "$tmp/nul.errors"
printf 'north_arcmin 1\nnorth_arcmin 2\n' >"$tmp/dup.errors"
refused "errors file duplicate key" "$tmp/dup.errors:2: north_arcmin given twice" "$build/hexsim" "${pr[@]}" "$tmp/dup.errors"

# --- the hexacu configuration ----------------------------------------------------------------------
printf '# test\nduration 1\n' >"$tmp/acu.conf"
cf=(--bus none0,none1 --config)
each_bad_file "hexacu config" "$build/hexacu" "${cf[@]}" @
with_nul "$tmp/acu.conf" "$tmp/nul.conf" 2
refused "hexacu config NUL" "$tmp/nul.conf:2: NUL byte at column 1" "$build/hexacu" "${cf[@]}" "$tmp/nul.conf"
printf 'duration 1\nduration 2\n' >"$tmp/dup.conf"
refused "hexacu config duplicate key" "$tmp/dup.conf:2: duplicate key 'duration' (first on line 1)" "$build/hexacu" "${cf[@]}" "$tmp/dup.conf"
finish files
