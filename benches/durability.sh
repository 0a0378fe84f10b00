#!/usr/bin/env bash
# The durability table of BENCHMARKS.md: the thesis 2/4-DOF cases and the half car at 3.5x force
# under the thesis' fixed-FRF law (the scenario's own gains) and the product default `auto`, with
# the final drive's damage ratios, PSD error and response peak ratio beside the RMS error (each
# the worst output channel's; default figure settings: slopes 3, 5, 8, Welch segment 1024, PSD
# error from the first line above 0 Hz to Nyquist; acceptance: the default damage band).
# Usage: benches/durability.sh [path/to/rigloop]   (build first: cargo build --release --bins)
set -euo pipefail
cd "$(dirname "$0")/.."
R=${1:-target/release/rigloop}
first=--header
row() { local case=$1; shift; "$R" compare --quiet --laws fixed-frf,auto --markdown "$case" --durability $first "$@" || true; first=; }
for s in thesis-2dof-lin thesis-2dof-nl thesis-4dof-lin thesis-4dof-nl; do
    row "$s" --scenario "$s"
done
for seed in 1 2 3; do
    row "halfcar-3x seed $seed 0-20 Hz" --config benches/laws/halfcar-3x.toml --set "seed=$seed" \
        --set 'target.force=[{ kind = "random", amplitude = 35000.0, band = [0.0, 20.0] }]'
done
