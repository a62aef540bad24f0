#!/usr/bin/env bash
# Regenerates the prepared beds in data/states/: finished `run silo` runs (poured, settled, walls
# slid, profile measured) saved as state files, from which the everyday tests start their drags
# instead of pouring. A state file continues with the same bits as the run that wrote it, and
# the full tier (`scripts/test.sh --full`, tests/drag.rs `full::stored_beds_are_fresh_pours`)
# pours each bed again and checks that it gives these bytes. Run this after any change of the
# physics or of the state-file layout (the golden hash or FORMAT_VERSION changed): the everyday
# tier refuses beds made under another golden hash.
#   scripts/make-states.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
dir=data/states
mkdir -p "$dir"
golden=$(sed -n 's/^pub const GOLDEN_3000: u64 = \(0x[0-9a-f_]*\);/\1/p' src/scene/silo/mod.rs)
# name, then the silo's keys: the drag scene's bed (a 10 mm wide box, its dt of 4e-6 s) with these
# counts and lengths.
beds=(
  "drag-bed-700 count=700 length=0.03 width=0.01 dt=4e-6"
  "drag-bed-1800 count=1800 length=0.03 width=0.01 dt=4e-6"
  "drag-bed-3600-frictionless-walls count=3600 length=0.06 width=0.01 wall_friction=0 dt=4e-6"
)
{
  echo "# Prepared beds"
  echo
  echo "Finished silo runs saved as state files (\`grainlab run silo --save-state\`), from which the"
  echo "everyday drag tests start instead of pouring. Made by \`scripts/make-states.sh\` with the physics"
  echo "whose golden hash (\`GOLDEN_3000\`, src/scene/silo/mod.rs) is **$golden**; the tests refuse them"
  echo "under another. The full tier pours each again and checks that it gives the same bytes."
  echo
  echo "| file | command | bytes |"
  echo "| --- | --- | --- |"
} > "$dir/README.md.tmp"
for bed in "${beds[@]}"; do
  read -r name keys <<<"$bed"
  sets=()
  for kv in $keys; do sets+=(--set "$kv"); done
  echo "$name: grainlab run silo ${sets[*]}"
  target/release/grainlab run silo "${sets[@]}" --save-state "$dir/$name.state" --out "target/make-states/$name" > /dev/null
  echo "| \`$name.state\` | \`grainlab run silo ${sets[*]} --save-state $dir/$name.state\` | $(stat -c %s "$dir/$name.state") |" >> "$dir/README.md.tmp"
done
mv "$dir/README.md.tmp" "$dir/README.md"
cat "$dir/README.md"
