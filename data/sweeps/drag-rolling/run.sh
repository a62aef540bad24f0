#!/usr/bin/env bash
# The default drag at mu_r = 0 and 0.1 (grains, walls and rod), beds (seeds) 1-3, one run at a time.
#   GRAINLAB=target/release/grainlab OUT=out/drag-rolling data/sweeps/drag-rolling/run.sh
set -euo pipefail
g=${GRAINLAB:-target/release/grainlab}
for s in 1 2 3; do for mur in 0 0.1; do echo "$mur $s"; done; done | \
  xargs -P 1 -n 2 sh -c "$g run drag --set rolling_friction=\$0 --set wall_rolling_friction=\$0 --set seed=\$1 --out ${OUT:-out/drag-rolling}/mur-\$0-seed-\$1 > /dev/null"
