#!/usr/bin/env bash
# track30 (track30_wind.scn: absolute times) on the realistic plant at mean winds 0 5 10 20 25 30 m/s (docs/plant.md): one summary per
# speed in build/plant/wind_SPEED.txt, then the plot docs/img/plant_wind.png (host-sim/plot_wind.py).
# Usage: scripts/plant_sweep.sh [PLANT_FILE] [SPEEDS...]
set -euo pipefail
plant=${1:-host-sim/plants/amiba.plant}
shift || true
speeds=${*:-0 5 10 20 25 30}
mkdir -p build/plant
for v in $speeds; do
    "${HEXSIM:-build/hexsim}" run --plant "$plant" --wind "$v,60" --seed 1 --scenario host-sim/scenarios/track30_wind.scn \
        --telemetry build/plant/wind_$v.csv > build/plant/wind_$v.txt
    echo "wind $v m/s: build/plant/wind_$v.txt"
done
python3 host-sim/plot_wind.py build/plant docs/img/plant_wind.png $speeds
