#!/usr/bin/env bash
# The drag study's box, depth and speed sweeps (docs/drag.md, "The box, the depth and the speed"):
# the app's drag (scenes/app-drag.toml: grains of r = 1 mm, E = 1e7 Pa, dt = 8e-6 s, a 6 mm rod)
# at mu_w = mu_g = 0.5, each point on three beds (seeds 1, 2, 3), the grain count scaled with the
# box so that the bed keeps its depth. Each sweep is resumable: run the script again to finish.
#   scripts/drag-box-study.sh OUT [width|length|boxes|boxes2|depth|speed|behind|size]...   (default: all)
# About 75 minutes on 2 cores for all.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: scripts/drag-box-study.sh OUT [width|length|boxes|boxes2|depth|speed|behind|size]...}
shift
studies=${*:-width length boxes boxes2 depth speed behind size}
grainlab=${GRAINLAB:-target/release/grainlab}
[ -x "$grainlab" ] || cargo build --release
sweep() { "$grainlab" sweep scenes/app-drag.toml --mu-w 0.5 --mu-g 0.5 --seeds 1,2,3 "$@"; }
for s in $studies; do
  case $s in
    # W/D = 1.3, 2, 3, 4.5 in the app's 40 mm box (the rod's front ends 7 mm = 1.2 D from the end wall).
    width) sweep --vary width:count=0.008:1200,0.012:1800,0.018:2700,0.027:4050 --out "$out/width" ;;
    # The clearance ahead: L = 40, 60, 80 mm (1.2, 4.5, 7.8 D past the rod's front at the end) at W = 18 mm.
    length) sweep --set width=0.018 --vary length:count=0.04:2700,0.06:4050,0.08:5400 --out "$out/length" ;;
    # The boxes the default is chosen from, each against W and L enlarged by half: (12, 60) ->
    # (18, 90) and (18, 60) -> (27, 90) mm; (18, 60) is in the length sweep.
    boxes) sweep --vary width:length:count=0.012:0.06:2700,0.018:0.09:6075,0.027:0.09:9112 --out "$out/boxes" ;;
    # (27, 90) -> (40.5, 135) mm.
    boxes2) sweep --vary width:length:count=0.0405:0.135:20503 --out "$out/boxes2" ;;
    # h/D = 1 to 6 in the chosen box (W = 18, L = 60 mm), a bed 48 mm deep (6,600 grains).
    depth) sweep --set width=0.018 --set length=0.06 --set count=6600 --vary intruder_depth=0.006,0.012,0.018,0.024,0.03,0.036 --out "$out/depth" ;;
    # The speed from 0.04 down to 0.01 m/s (inertial number about 0.055 down to 0.014) in the box
    # W = 18, L = 60 mm at h = 2 D.
    speed) sweep --set width=0.018 --set length=0.06 --set count=4050 --vary intruder_speed=0.01,0.02,0.04 --out "$out/speed" ;;
    # The clearance behind: the rod starting 1.2, 2.2 and 3.2 D from the end wall behind it
    # (x = 10, 16, 22 mm) at W = 18 mm, the box longer by as much so that 4.5 D stay ahead at the end.
    behind) sweep --set width=0.018 --vary intruder_start:length:count=0.01:0.06:4050,0.016:0.066:4455,0.022:0.072:4860 --out "$out/behind" ;;
    # D/d = 3, 4.5, 6: the rod 6, 9, 12 mm across with the box, its depth, start and travel
    # scaled with it (W = 3 D, L = 10 D, h = 2 D, from 1.2 D off the wall behind, 3.3 D of travel)
    # and the bed about 4.7 D deep (4,050, 13,669, 32,400 grains of the same size).
    size) sweep --vary intruder_diameter:width:length:intruder_start:intruder_depth:drag_distance:count=0.006:0.018:0.06:0.01:0.012:0.02:4050,0.009:0.027:0.09:0.015:0.018:0.03:13669,0.012:0.036:0.12:0.02:0.024:0.04:32400 --out "$out/size" ;;
    *) echo "unknown study $s (width, length, boxes, boxes2, depth, speed, behind, size)" >&2; exit 2 ;;
  esac
done
