#!/usr/bin/env bash
# The silo at mu_r = 0 and 0.1 (grains and walls), 2,000 grains, seeds 1-20, the default dt, one run at a time.
#   GRAINLAB=target/release/grainlab OUT=out/silo-rolling data/sweeps/silo-rolling/run.sh
set -euo pipefail
g=${GRAINLAB:-target/release/grainlab}
for mur in 0 0.1; do for s in $(seq 1 20); do echo "$mur $s"; done; done | \
  xargs -P 1 -n 2 sh -c "$g run silo --set count=2000 --set rolling_friction=\$0 --set wall_rolling_friction=\$0 --set seed=\$1 --out ${OUT:-out/silo-rolling}/mur-\$0-seed-\$1 > /dev/null"
