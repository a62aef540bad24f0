#!/usr/bin/env bash
# Time LIGGGHTS or LAMMPS (Debian packages) on a grainlab packing file, for side-by-side benchmarks.
#   scripts/time-anchor.sh liggghts data/packings/silo-10000.txt [STEPS] [NPROCS]
# The decks are data/anchors/{liggghts,lammps}/ (see data/anchors/README.md for their source).
# Prints one line: ANCHOR code=... N=... nprocs=... steps=... seconds=... psps=...
# The packing file is grainlab's format (x y z r, y vertical); the decks use z vertical, so y and z
# are swapped on the way in. Work files go to a temporary folder; nothing here is written.
set -euo pipefail
here="$(cd "$(dirname "$0")/../data/anchors" && pwd)"
code=${1:?liggghts or lammps}; packing=${2:?packing file}; steps=${3:-5000}; np=${4:-1}
case "$code" in liggghts) exe=liggghts;; lammps) exe=lmp;; *) echo "unknown code $code" >&2; exit 2;; esac
if ! command -v "$exe" >/dev/null || { [ "$np" -gt 1 ] && ! command -v mpirun >/dev/null; }; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq && apt-get install -y -qq liggghts lammps openmpi-bin >/dev/null
fi
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
python3 - "$packing" "$work/packing.data" <<'PY'
import sys
rows = [list(map(float, l.split())) for l in open(sys.argv[1]) if l.strip() and not l.startswith("#")]
top = max(r[1] + r[3] for r in rows)
with open(sys.argv[2], "w") as f:
    f.write(f"grainlab packing {sys.argv[1]}\n\n{len(rows)} atoms\n2 atom types\n\n")
    f.write(f"0 0.02 xlo xhi\n0 0.02 ylo yhi\n0 {top + 0.002:.6f} zlo zhi\n\nAtoms\n\n")
    for i, (x, y, z, r) in enumerate(rows, 1):
        f.write(f"{i} 1 {2*r:.9g} 2500 {x:.12e} {z:.12e} {y:.12e}\n")
PY
launch=""; [ "$np" -gt 1 ] && launch="mpirun --allow-run-as-root -np $np"
(cd "$work" && $launch $exe -in "$here/$code/silo_bench.in" -var incdir "$here/$code" \
   -var datafile "$work/packing.data" -var nsteps "$steps" -log "$work/log" > "$work/screen" 2>&1) \
   || { tail -20 "$work/screen" >&2; exit 1; }
grep -E '^Loop time of' "$work/log" | tail -1 | while read -r _ _ _ secs _ p _ _ st _ _ natoms _; do
  awk -v c="$code" -v n="$natoms" -v p="$p" -v s="$st" -v t="$secs" \
    'BEGIN{printf "ANCHOR code=%s N=%d nprocs=%d steps=%d seconds=%.4f psps=%.4g\n", c, n, p, s, t, n*s/t}'
done
