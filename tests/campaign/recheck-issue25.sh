#!/usr/bin/env bash
# Re-runs issue 25's "wrongly accepted", "run without bound" and "abort" cases
# against a built binary and prints one table line per case: exit code, wall
# time, and the first line of the message. A case "passes wrongly" when it
# exits 0 without a warning, or runs past its limit (30 s; 124 = timed out).
#   tests/campaign/recheck-issue25.sh [path/to/springid]
# Needs python3 (for building inputs) and zip for the phyphox case.
set -u
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BIN=${1:-$ROOT/target/release/springid}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
LIMIT=${LIMIT:-30}

craig() { # fresh copy of craig-2017 with only free-1 (and the others named)
  local d=$WORK/$1; shift
  mkdir -p "$d/runs"
  cp "$ROOT"/datasets/craig-2017/{rig.toml,pull-test.csv,sensor-angle.csv,sensor-stretch.csv,recipe.toml} "$d/"
  for r in free-1 "$@"; do cp "$ROOT"/datasets/craig-2017/runs/$r.{csv,toml} "$d/runs/"; done
  echo "$d"
}
video() { local d=$WORK/$1; mkdir -p "$d"; cp -r "$ROOT"/datasets/video-rig/{rig.toml,pull-test.csv,runs} "$d/"; echo "$d"; }
# map CSV data rows: python expression over list v (floats), prints new row
maprows() { python3 - "$1" "$2" <<'PY'
import sys
path, expr = sys.argv[1], sys.argv[2]
out = []
for line in open(path):
    s = line.rstrip("\n")
    if s and (s[0].isdigit() or s[0] == "-"):
        v = [float(c) for c in s.split(",")]
        r = eval(expr)
        if r is None: continue
        s = ",".join(repr(x) for x in r)
    out.append(s)
open(path, "w").write("\n".join(out) + "\n")
PY
}

printf '%-44s %4s %6s  %s\n' CASE EXIT SEC "FIRST LINE OF MESSAGE (stderr, else stdout)"
row() { # name, command...
  local name=$1; shift
  local t0=$(date +%s.%N)
  ( cd "$WORK" && timeout "$LIMIT" "$@" >"$WORK/out" 2>"$WORK/err" )
  local rc=$?
  local t1=$(date +%s.%N)
  # The first telling line (a "N problems found:" header is followed by the problem).
  local msg=$(cat "$WORK/err" "$WORK/out" | grep -iE 'error|warn|refus|not |tension|slack|quantis|budget|grid|stopped|question|problem|:[0-9]+:' | grep -v 'problems\? found:$' | head -1 | cut -c1-170)
  [ -z "$msg" ] && msg=$(head -c 150 "$WORK/err" | head -1)
  printf '%-44s %4s %6.1f  %s\n' "$name" "$rc" "$(echo "$t1 - $t0" | bc)" "$msg"
}

echo "== wrongly accepted =="
D=$(craig pt500); sed -i 's/^pretension_N = .*/pretension_N = 500.0/' "$D/rig.toml"
row "pretension 500 N: check" "$BIN" check "$D"
row "pretension 500 N: fit" "$BIN" fit "$D" --runs free-1 --no-profile --fits-dir "$D/f"
D=$(craig grams); maprows "$D/pull-test.csv" '[v[0]*1000/9.81, v[1]]' 2>/dev/null || python3 - "$D/pull-test.csv" <<'PY'
import sys
p=sys.argv[1]; L=open(p).read().splitlines(); o=[]
for s in L:
    c=s.split(",")
    try: c[0]=repr(float(c[0])*1000/9.81)
    except ValueError: pass
    o.append(",".join(c))
open(p,"w").write("\n".join(o)+"\n")
PY
row "pull test in grams: calibrate" "$BIN" calibrate "$D" --force
D=$(craig rdot); sed -i 's/^r_dot = .*/r_dot = 50.0/' "$D/runs/free-1.toml"
row "r_dot = 50 in run TOML: fit" "$BIN" fit "$D" --runs free-1 --no-profile --fits-dir "$D/f"
D=$(craig round); maprows "$D/runs/free-1.csv" '[v[0], round(v[1]*100)/100, v[2]]'
row "stretch rounded to 1 cm: check" "$BIN" check "$D"
row "stretch rounded to 1 cm: fit" "$BIN" fit "$D" --runs free-1 --no-profile --fits-dir "$D/f"
D=$(video camcm); maprows "$D/runs/free-1.csv" '[v[0], v[1]*100, v[2]*100]'
row "camera track in cm: check" "$BIN" check "$D"
row "camera track in cm: fit --robust huber" "$BIN" fit "$D" --no-profile --robust huber --fits-dir "$D/f"
D=$(craig sim)
row "simulate from theta = pi" "$BIN" simulate --rig "$D/rig.toml" --model design --initial theta=3.14159 --duration 5 --out "$D/a.csv"
row "simulate from r = 1000 m" "$BIN" simulate --rig "$D/rig.toml" --model design --initial r=1000 --duration 5 --out "$D/b.csv"
D=$(craig freefix)
row "--free k --fix k=170" "$BIN" fit "$D" --runs free-1 --free k --fix k=170 --fits-dir "$D/f"
row "--runs free-1,free-1" "$BIN" fit "$D" --runs free-1,free-1 --fits-dir "$D/f"
row "--prior k=100+-0.01 (data say 170.7)" "$BIN" fit "$D" --runs free-1 --no-profile --prior k=100+-0.01 --fits-dir "$D/f2"
# A Tracker export in metres (the video rig's track), imported as mm and as cm.
python3 - "$ROOT/datasets/video-rig/runs/free-1.csv" "$WORK/track-m.txt" "$WORK/track-cm.txt" <<'PY'
import sys
rows=[l.strip().split(",") for l in open(sys.argv[1]) if l[0].isdigit()]
open(sys.argv[2],"w").write("mass A\nt\tx\ty\n"+"".join(f"{r[0]}\t{r[1]}\t{r[2]}\n" for r in rows))
open(sys.argv[3],"w").write("mass A\nt\tx\ty\n"+"".join(f"{r[0]}\t{float(r[1])*100:.3f}\t{float(r[2])*100:.3f}\n" for r in rows))
PY
D=$(video trk-mm); rm -f "$D/runs/"*
row "import tracker --units mm on metres" "$BIN" import tracker "$WORK/track-m.txt" --into "$D" --run t1 --units mm
D=$(video trk-cm); rm -f "$D/runs/"*
row "import tracker in cm taken as metres" "$BIN" import tracker "$WORK/track-cm.txt" --into "$D" --run t1
row "  ... then fit" "$BIN" fit "$D" --runs t1 --no-profile --fits-dir "$D/f"
python3 -c "
import sys
rows=[l for l in open('$ROOT/datasets/craig-2017/runs/free-1.csv') if l[0].isdigit()]
open('$WORK/plain.csv','w').write('time,stretch,angle\n'+''.join(rows))"
D=$(craig scale0)
row "import csv --scale stretch=0" "$BIN" import csv "$WORK/plain.csv" --into "$D" --run s0 --map t=time:s,stretch=stretch:m,angle=angle:rad --scale stretch=0
D=$(craig short); maprows "$D/runs/free-1.csv" 'v if v[0] <= 0.5 else None'
row "a 0.5 s record: fit" "$BIN" fit "$D" --runs free-1 --no-profile --fits-dir "$D/f"
D=$(craig swing); maprows "$D/runs/free-1.csv" '[v[0], v[2]]'; sed -i 's/^time_s,stretch_m,angle_rad/time_s,angle_rad/' "$D/runs/free-1.csv"
row "--free k,Ft on a swing-only run" "$BIN" fit "$D" --runs free-1 --free k,Ft --fits-dir "$D/f"
D=$(craig noise); maprows "$D/runs/free-1.csv" '[v[0], 0.0696 + 3e-4*__import__("random").gauss(0,1), 2e-3*__import__("random").gauss(0,1)]'
row "plan on a motionless bob" "$BIN" plan "$D" --out "$D/p"
row "angle only noise: fit truth" "$BIN" fit "$D" --runs free-1 --no-profile --fits-dir "$D/f"
D=$(craig res)
row "resonance --amplitudes 1e6" "$BIN" resonance "$D" --amplitudes 1e6
D=$(craig degrad free-3); maprows "$D/runs/free-3.csv" '[v[0], v[1], v[2]*57.29578]'
row "degrees labelled radians (small): check" "$BIN" check "$D"
echo "== run without bound (limit ${LIMIT} s) =="
D=$(craig bound)
row "fit --noise stretch_m=1e-300" "$BIN" fit "$D" --runs free-1 --no-profile --noise stretch_m=1e-300 --fits-dir "$D/f1"
row "--bootstrap 10000 --max-iter 1" "$BIN" fit "$D" --runs free-1 --no-profile --bootstrap 10000 --max-iter 1 --fits-dir "$D/f2"
row "--bootstrap 10000" "$BIN" fit "$D" --runs free-1 --no-profile --bootstrap 10000 --fits-dir "$D/f3"
row "--bootstrap 1000" "$BIN" fit "$D" --runs free-1 --no-profile --bootstrap 1000 --fits-dir "$D/f4"
row "plan --grid 1000000" "$BIN" plan "$D" --grid 1000000 --out "$D/p1"
row "plan --verify 1000000000" "$BIN" plan "$D" --verify 1000000000 --out "$D/p2"
row "plan --verify 1000" "$BIN" plan "$D" --verify 1000 --out "$D/p3"
row "verdict-check --n 1000000000000" "$BIN" verdict-check "$D/recipe.toml" --n 1000000000000
row "verdict-check --n 1000" "$BIN" verdict-check "$D/recipe.toml" --n 1000
"$BIN" simulate --rig "$D/rig.toml" --model design --initial theta=0.05 --duration 10000 --rate 100 --out "$D/runs/long.csv" --quiet 2>/dev/null
printf 'kind = "free"\nrole = "estimate"\n[initial]\nr_dot = 0.0\ntheta_dot = 0.0\n' > "$D/runs/long.toml"
row "a 10^6-row run: fit" "$BIN" fit "$D" --runs long --no-profile --fits-dir "$D/f5"
python3 - "$WORK/big.zip" <<'PY'
import sys, zipfile
with zipfile.ZipFile(sys.argv[1], "w", zipfile.ZIP_DEFLATED) as z:
    z.writestr("meta/device.csv", "property,value\n")
    z.writestr("Raw Data.csv", "Time (s),Gyroscope x (rad/s)\n" + "0.0,0.0\n" * (240 * 1024 * 1024 // 8))
PY
D=$(craig zip)
row "phyphox zip with a 240 MB member" "$BIN" import phyphox "$WORK/big.zip" --into "$D" --run z
echo "== aborts =="
row "plan --durations 1e9" "$BIN" plan "$D" --durations 1e9 --out "$D/p4"
sed -i 's/^duration_s = .*/duration_s = 1e9/' "$D/recipe.toml"
row "synth duration_s = 1e9" "$BIN" synth "$D/recipe.toml" --out "$D/s"
