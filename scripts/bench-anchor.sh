#!/usr/bin/env bash
# Side-by-side throughput: LIGGGHTS (Debian package, scripts/time-anchor.sh) and grainlab on the
# same settled packing (data/packings), then grainlab's scaling from 2,000 to 160,000 grains.
#   scripts/bench-anchor.sh [STEPS] [ROUNDS]       (default 4,000 steps, 4 rounds)
#   GRAINLAB=path/to/grainlab scripts/bench-anchor.sh   (time another build)
#   BASELINE=path/to/grainlab scripts/bench-anchor.sh   (also time that build, right after this one's
#                                                         10k and 160k 1-thread cases: before/after ratios)
# Each round runs every case once, back to back: on a shared machine the load changes from round to
# round and within one, so each ratio compares runs next to each other in time. grainlab's 1-thread
# case runs just before and just after LIGGGHTS, and the figure against LIGGGHTS is their mean; the
# 2-thread case runs right after, against the 1-thread run just before it; the 2,000- and
# 160,000-grain cases run one after the other. Every grainlab case runs the same number of
# particle-steps (10,000 grains × STEPS). Prints each JSON line (grainlab) and ANCHOR line
# (LIGGGHTS) as it comes, then each round's ratios, which targets each round meets, and the medians.
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-4000}
rounds=${2:-4}
if [ -z "${GRAINLAB:-}" ]; then cargo build --release --quiet; GRAINLAB=./target/release/grainlab; fi
out=$(mktemp); trap 'rm -f "$out"' EXIT
tag() { sed "s/^/$1 /" | tee -a "$out"; }
gl() { "$GRAINLAB" bench "$@"; }
p10=data/packings/silo-10000.txt
for r in $(seq "$rounds"); do
  gl --packing "$p10" --steps "$steps" --threads 1 | tag "$r 10k-1a"
  scripts/time-anchor.sh liggghts "$p10" "$steps" 1 | tag "$r liggghts"
  gl --packing "$p10" --steps "$steps" --threads 1 | tag "$r 10k-1b"
  [ -n "${BASELINE:-}" ] && "$BASELINE" bench --packing "$p10" --steps "$steps" --threads 1 | tag "$r base-10k-1"
  gl --packing "$p10" --steps "$steps" --threads 2 | tag "$r 10k-2"
  gl --packing data/packings/silo-2000.txt --steps $((steps * 5)) --threads 1 | tag "$r 2k-1"
  gl --packing "$p10" --steps $((steps / 16)) --threads 1 --replicate 4x4 | tag "$r 160k-1"
  [ -n "${BASELINE:-}" ] && "$BASELINE" bench --packing "$p10" --steps $((steps / 16)) --threads 1 --replicate 4x4 | tag "$r base-160k-1"
  gl --packing "$p10" --steps $((steps / 16)) --threads 2 --replicate 4x4 | tag "$r 160k-2"
  gl --packing "$p10" --steps $((steps / 4)) --threads 1 --replicate 2x2 | tag "$r 40k-1"
done
python3 - "$out" <<'PY'
import json, statistics, sys
runs = {}
for line in open(sys.argv[1]):
    r, case, rest = line.split(" ", 2)
    if case == "liggghts":
        psps = float(rest.split("psps=")[1])
    else:
        psps = json.loads(rest)["particle_steps_per_s"]
    runs.setdefault(int(r), {})[case] = psps
for c in runs.values():
    # The mean of the runs around LIGGGHTS (the 2-thread case compares with 10k-1b, just before it).
    c["10k-1"] = (c["10k-1a"] + c["10k-1b"]) / 2
ns = lambda psps: 1e9 / psps
print("\nround | LIGGGHTS psps | grainlab 1 thread, before / after LIGGGHTS | mean (x LIGGGHTS) | 2 threads (x the 1-thread run before it) | ns per particle-step 2k / 10k / 40k / 160k (160k/2k) | 160k 2 threads (x 1 thread)")
for r, c in sorted(runs.items()):
    print(f"{r} | {c['liggghts']:.3g} | {c['10k-1a']:.3g} / {c['10k-1b']:.3g} | {c['10k-1']:.3g} ({c['10k-1'] / c['liggghts']:.2f}) | {c['10k-2']:.3g} ({c['10k-2'] / c['10k-1b']:.2f}) | "
          f"{ns(c['2k-1']):.0f} / {ns(c['10k-1']):.0f} / {ns(c['40k-1']):.0f} / {ns(c['160k-1']):.0f} ({c['2k-1'] / c['160k-1']:.2f}) | "
          f"{c['160k-2']:.3g} ({c['160k-2'] / c['160k-1']:.2f})")
targets = [
    ("1 thread >= 3 x LIGGGHTS", lambda c: c["10k-1"] / c["liggghts"] >= 3.0),
    ("2 threads >= 1.8 x 1 thread", lambda c: c["10k-2"] / c["10k-1b"] >= 1.8),
    ("160k cost within 25 % of 2k", lambda c: c["2k-1"] / c["160k-1"] <= 1.25),
]
for name, met in targets:
    ok = [r for r, c in sorted(runs.items()) if met(c)]
    print(f"{name}: met in {len(ok)} of {len(runs)} rounds {ok}")
med = lambda f: statistics.median(f(c) for c in runs.values())
print(f"medians over the rounds: 1 thread {med(lambda c: c['10k-1'] / c['liggghts']):.2f} x LIGGGHTS, "
      f"2 threads {med(lambda c: c['10k-2'] / c['10k-1b']):.2f} x 1 thread, 160k/2k cost {med(lambda c: c['2k-1'] / c['160k-1']):.2f}")
if all("base-10k-1" in c for c in runs.values()):
    print("this build against the baseline's (BASELINE), per round, 10k / 160k on 1 thread: "
          + ", ".join(f"{c['10k-1b'] / c['base-10k-1']:.3f} / {c['160k-1'] / c['base-160k-1']:.3f}" for _, c in sorted(runs.items())))
    print(f"medians: this build / the baseline {med(lambda c: c['10k-1b'] / c['base-10k-1']):.3f} at 10k, "
          f"{med(lambda c: c['160k-1'] / c['base-160k-1']):.3f} at 160k (particle-steps/s)")
best = max(runs, key=lambda r: runs[r]["liggghts"])
print(f"least disturbed round (fastest LIGGGHTS): {best}")
PY
