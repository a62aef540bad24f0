#!/usr/bin/env bash
# Side-by-side throughput in one run: LIGGGHTS (Debian package, via ../shared/anchors/bench.sh) and
# grainlab on the same settled packing, then grainlab's scaling from 2,000 to 160,000 grains.
#   scripts/bench-anchor.sh [STEPS]
# Prints JSON lines (grainlab) and ANCHOR lines (LIGGGHTS); compare as ratios of one run.
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-2000}
shared=../shared
cargo build --release --quiet
gl() { ./target/release/grainlab bench "$@"; }
"$shared/anchors/bench.sh" liggghts "$shared/packings/silo-10000.txt" "$steps" 1
gl --packing "$shared/packings/silo-10000.txt" --steps "$steps" --threads 1
gl --packing "$shared/packings/silo-10000.txt" --steps "$steps" --threads 2
"$shared/anchors/bench.sh" liggghts "$shared/packings/silo-10000.txt" "$steps" 1
gl --packing "$shared/packings/silo-2000.txt" --steps "$steps" --threads 1
gl --packing "$shared/packings/silo-10000.txt" --steps $((steps / 4)) --threads 1 --replicate 2x2
gl --packing "$shared/packings/silo-10000.txt" --steps $((steps / 16)) --threads 1 --replicate 4x4
gl --packing "$shared/packings/silo-10000.txt" --steps $((steps / 16)) --threads 2 --replicate 4x4
