#!/usr/bin/env bash
# hextool sky against an independent pyerfa atco13 (phpa = 0, no refraction) to 1 mas, and its
# bad-input handling (exit 2, exactly one line on stderr).
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
tool="$build/hextool"
PY=/usr/bin/python3

# check NAME -- hextool sky args...: compare the printed AZ EL HA DEC PA with pyerfa.
check() {
  local what=$1; shift
  local out rc
  out=$("$tool" sky "$@" 2>&1); rc=$?
  if [ "$rc" -ne 0 ]; then bad "$what: exit $rc: $out"; return; fi
  local msg
  if msg=$("$PY" - "$out" "$@" <<'EOF' 2>&1
import sys, warnings
import numpy as np
import erfa
warnings.simplefilter("ignore")  # ERFA's "dubious year" for dates past its leap-second table
out = sys.argv[1].split()
toks = []
for t in sys.argv[2:]:
    toks += t.split("=", 1) if t.startswith("--") and "=" in t else [t]
args = dict(zip(toks[0::2], toks[1::2]))
if len(out) != 5:
    sys.exit("expected 5 fields, got: %r" % sys.argv[1])
az, el, ha, dec, pa = (np.radians(float(v)) for v in out)
utc = args["--utc"].rstrip("Z")
date, time = utc.split("T")
y, mo, d = (int(v) for v in date.split("-"))
h, mi, s = time.split(":")
u1, u2 = erfa.dtf2d("UTC", y, mo, d, int(h), int(mi), float(s))
ra0 = np.radians(float(args["--ra"]) * 15.0)
dec0 = np.radians(float(args["--dec"]))
mas = np.radians(1.0 / 3.6e6)
pr = float(args.get("--pmra", 0)) * mas / np.cos(dec0)   # mu_alpha* -> dRA/dt
pd = float(args.get("--pmdec", 0)) * mas
lat = np.radians(float(args.get("--lat", 19.536)))
lon = np.radians(float(args.get("--lon", -155.576)))
hm = float(args.get("--height", 3396.0))
dut1 = float(args.get("--dut1", 0.0))
aob, zob, hob, dob, rob, eo = erfa.atco13(ra0, dec0, pr, pd, 0.0, 0.0, u1, u2, dut1,
                                          lon, lat, hm, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0e6)
e_azel = erfa.seps(az, el, aob, np.pi / 2 - zob) / mas
e_hadec = erfa.seps(-ha, dec, -hob, dob) / mas
e_pa = abs(erfa.anpm(pa - erfa.hd2pa(hob, dob, lat))) / mas
if not (e_azel < 1.0 and e_hadec < 1.0 and e_pa < 1.0):
    sys.exit("azel %.3g mas, hadec %.3g mas, pa %.3g mas" % (e_azel, e_hadec, e_pa))
EOF
  ); then ok; else bad "$what: $msg"; fi
}

check "Crab, Mauna Loa default site" --utc 2026-12-14T20:00:00 --ra 5.575538889 --dec 22.0145
check "fractional seconds and Z"     --utc 2026-12-14T08:30:15.123456789Z --ra 5.575538889 --dec 22.0145 --dut1 0.087
check "Barnard's star, proper motion" --utc 2027-06-21T11:00:00Z --ra 17.963472 --dec 4.693391 --pmra -802.803 --pmdec 10362.542 --dut1 -0.12
check "near the pole"                --utc 2026-03-20T00:00:00Z --ra 2.530301 --dec 89.264109 --pmra 44.48 --pmdec -11.85
check "south, below the horizon"     --utc 2027-01-05T03:04:05Z --ra 6.399197 --dec -52.695661 --pmra 19.93 --pmdec 23.24
check "other site, --opt=value"      --utc=2026-09-01T23:59:59.5 --ra=12.0 --dec=-30.0 --lat=-23.0229 --lon=-67.7552 --height=5080

# Bad input: exit 2, one line on stderr.
ok_args=(--utc 2026-12-14T20:00:00 --ra 5.5 --dec 22)
expect_bad_input "no arguments" "missing --utc" "$tool" sky
expect_bad_input "missing --utc" "missing --utc" "$tool" sky --ra 5.5 --dec 22
expect_bad_input "missing --ra" "missing --ra" "$tool" sky --utc 2026-12-14T20:00:00 --dec 22
expect_bad_input "missing --dec" "missing --dec" "$tool" sky --utc 2026-12-14T20:00:00 --ra 5.5
expect_bad_input "unknown option" "unknown argument '--frobnicate'" "$tool" sky "${ok_args[@]}" --frobnicate 1
expect_bad_input "stray positional" "unknown argument 'extra'" "$tool" sky "${ok_args[@]}" extra
expect_bad_input "option without value" "option --dec needs a value" "$tool" sky --utc 2026-12-14T20:00:00 --ra 5.5 --dec
expect_bad_input "option given twice" "option --ra given twice" "$tool" sky "${ok_args[@]}" --ra 6
expect_bad_input "ra not a number" "--ra: 'abc' is not a finite number" "$tool" sky --utc 2026-12-14T20:00:00 --ra abc --dec 22
expect_bad_input "ra trailing junk" "--ra: '5.5h' is not a finite number" "$tool" sky --utc 2026-12-14T20:00:00 --ra 5.5h --dec 22
expect_bad_input "dec NaN" "--dec: 'nan' is not a finite number" "$tool" sky --utc 2026-12-14T20:00:00 --ra 5.5 --dec nan
expect_bad_input "ra inf" "--ra: 'inf' is not a finite number" "$tool" sky --utc 2026-12-14T20:00:00 --ra inf --dec 22
expect_bad_input "pmra not a number" "--pmra: 'fast' is not a finite number" "$tool" sky "${ok_args[@]}" --pmra fast
expect_bad_input "dec above 90" "--dec must be within [-90, 90] deg" "$tool" sky --utc 2026-12-14T20:00:00 --ra 5.5 --dec 90.0001
expect_bad_input "dec below -90" "--dec must be within [-90, 90] deg" "$tool" sky --utc 2026-12-14T20:00:00 --ra 5.5 --dec -91
expect_bad_input "ra 24" "--ra must be within [0, 24) h" "$tool" sky --utc 2026-12-14T20:00:00 --ra 24 --dec 22
expect_bad_input "ra negative" "--ra must be within [0, 24) h" "$tool" sky --utc 2026-12-14T20:00:00 --ra -0.1 --dec 22
expect_bad_input "lat out of range" "--lat must be within [-90, 90] deg" "$tool" sky "${ok_args[@]}" --lat 95
expect_bad_input "dut1 out of range" "--dut1 must be within [-1, 1] s" "$tool" sky "${ok_args[@]}" --dut1 3
expect_bad_input "Feb 30" "'2026-02-30T00:00:00' is not a valid UTC date/time" "$tool" sky --utc 2026-02-30T00:00:00 --ra 5.5 --dec 22
expect_bad_input "month 13" "'2026-13-01T00:00:00' is not a valid UTC date/time" "$tool" sky --utc 2026-13-01T00:00:00 --ra 5.5 --dec 22
expect_bad_input "hour 24" "'2026-12-14T24:00:00' is not a valid UTC date/time" "$tool" sky --utc 2026-12-14T24:00:00 --ra 5.5 --dec 22
expect_bad_input "leap second" "second 60 (a leap second)" "$tool" sky --utc 2016-12-31T23:59:60 --ra 5.5 --dec 22
expect_bad_input "not ISO8601" "'14 Dec 2026' is not YYYY-MM-DDTHH:MM:SS" "$tool" sky --utc "14 Dec 2026" --ra 5.5 --dec 22
expect_bad_input "date only" "'2026-12-14' is not YYYY-MM-DDTHH:MM:SS" "$tool" sky --utc 2026-12-14 --ra 5.5 --dec 22
expect_bad_input "10 fraction digits" "'2026-12-14T20:00:00.1234567890' is not YYYY-MM-DDTHH:MM:SS" "$tool" sky --utc 2026-12-14T20:00:00.1234567890 --ra 5.5 --dec 22
expect_bad_input "trailing junk after Z" "'2026-12-14T20:00:00Zx' is not YYYY-MM-DDTHH:MM:SS" "$tool" sky --utc 2026-12-14T20:00:00Zx --ra 5.5 --dec 22
expect_bad_input "outside int64 ns" "'2300-01-01T00:00:00' is not a valid UTC date/time" "$tool" sky --utc 2300-01-01T00:00:00 --ra 5.5 --dec 22
expect_exit 0 "valid input exits 0"         "$tool" sky "${ok_args[@]}"

finish sky
