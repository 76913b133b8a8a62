#!/usr/bin/env bash
# track30 (host-sim/scenarios/track30_wind.scn: absolute times) on the realistic plant at mean winds
# 0 5 10 20 25 30 m/s from 60 deg, seed 1 (docs/plant.md): one summary per speed in
# build/plant/wind_SPEED.txt; then 20 and 30 m/s steady (turbulence intensity 0: the station reads
# the mean, never above the 30 m/s stow threshold) in build/plant/steady_SPEED.txt; then the plot
# docs/img/plant_wind.png (host-sim/plot_wind.py, Debian's /usr/bin/python3 with matplotlib).
# Usage: scripts/plant_sweep.sh [PLANT_FILE]    (HEXSIM=path overrides build/hexsim)
set -euo pipefail
plant=${1:-host-sim/plants/amiba.plant}
hexsim=${HEXSIM:-build/hexsim}
speeds="0 5 10 20 25 30"
mkdir -p build/plant
run() {  # run PLANT SPEED OUT
    "$hexsim" run --plant "$1" --wind "$2,60" --seed 1 --scenario host-sim/scenarios/track30_wind.scn \
        --telemetry /dev/null > "$3"
    echo "wind $2 m/s ($1): $3"
}
for v in $speeds; do run "$plant" "$v" "build/plant/wind_$v.txt"; done
sed 's/^turbulence_intensity .*/turbulence_intensity 0/' "$plant" > build/plant/steady.plant
for v in 20 30; do run build/plant/steady.plant "$v" "build/plant/steady_$v.txt"; done
# The gains' measured justification (docs/plant.md "What the figures say"): no load model at 0 m/s,
# no wind feed-forward at 10 m/s, integral action on at 10 m/s.
sed 's/^load_mass_kg .*/load_mass_kg 0/;s/^load_joint_mass_kg .*/load_joint_mass_kg 0/' "$plant" > build/plant/nocomp.plant
sed 's/^wind_drag_area_face_m2 .*/wind_drag_area_face_m2 0/;s/^wind_drag_area_edge_m2 .*/wind_drag_area_edge_m2 0/' "$plant" > build/plant/noff.plant
sed 's/^ki_per_s2 .*/ki_per_s2 4/' "$plant" > build/plant/ki4.plant
run build/plant/nocomp.plant 0 build/plant/nocomp_0.txt
run build/plant/noff.plant 10 build/plant/noff_10.txt
run build/plant/ki4.plant 10 build/plant/ki4_10.txt
/usr/bin/python3 host-sim/plot_wind.py build/plant docs/img/plant_wind.png $speeds
