#!/usr/bin/env bash
# The silo's stress field averaged over beds (docs/silo.md, "The field over beds"): the silo of
# `run silo --set count=4000 --set dt=4e-6` poured with seeds 1 to N, then `field-over-beds` over them. Runs
# already finished (their summary.json written) are kept, so the script resumes.
#   scripts/silo-field-study.sh OUT [N]     (default N = 32: about 12 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: scripts/silo-field-study.sh OUT [N]}
n=${2:-32}
grainlab=${GRAINLAB:-target/release/grainlab}
[ -x "$grainlab" ] || cargo build --release
mkdir -p "$out/beds"
for s in $(seq 1 "$n"); do
  [ -f "$out/beds/seed-$s/summary.json" ] || echo "$s"
done | xargs -r -P "$(nproc)" -I{} "$grainlab" run silo --set count=4000 --set dt=4e-6 --set seed={} --out "$out/beds/seed-{}"
"$grainlab" field-over-beds $(for s in $(seq 1 "$n"); do echo "$out/beds/seed-$s"; done) --out "$out"
