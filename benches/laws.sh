#!/usr/bin/env bash
# The law table of BENCHMARKS.md: every case under the thesis' fixed-FRF law (with the
# scenario's own gains) and under the product default `auto` (default gain), side by side.
# Usage: benches/laws.sh [path/to/rigloop]   (build first: cargo build --release --bins)
set -euo pipefail
cd "$(dirname "$0")/.."
R=${1:-target/release/rigloop}
cmp() { "$R" compare --quiet --laws fixed-frf,auto "$@"; }
first=--header
row() { local case=$1; shift; cmp --markdown "$case" $first "$@" || true; first=; }
for s in thesis-2dof-lin thesis-2dof-nl thesis-4dof-lin thesis-4dof-nl thesis-2dof-nl-snr12 thesis-2dof-nl-snr30 \
    thesis-1dof-nl-random thesis-1dof-nl-chirp thesis-1dof-nl-cosine; do
    row "$s" --scenario "$s"
done
# The cubic 1-DOF rows again with the structure declared: auto then fits and inverts it
# (the restoring-force law); fixed-frf ignores the declaration.
for s in thesis-1dof-nl-random thesis-1dof-nl-chirp thesis-1dof-nl-cosine; do
    row "$s, structure sdof-cubic" --scenario "$s" --set 'iteration.structure="sdof-cubic"'
done
# The cubic random row played periodically (the thesis rows play from rest): what no periodic
# drive reaches.
row "sdof-cubic-random-periodic, structure sdof-cubic" --scenario sdof-cubic-random-periodic \
    --set 'iteration.structure="sdof-cubic"'
# The linear 1-DOF rows with their structure declared (rigloop thesis' product column).
for s in thesis-1dof-lin-random thesis-1dof-lin-chirp thesis-1dof-lin-cosine; do
    row "$s, structure sdof-linear" --scenario "$s" --set 'iteration.structure="sdof-linear"'
done
for seed in 1 2 3; do
    for band in 20 30; do
        row "halfcar-3x seed $seed 0-$band Hz" --config benches/laws/halfcar-3x.toml --set "seed=$seed" \
            --set "target.force=[{ kind = \"random\", amplitude = 35000.0, band = [0.0, $band.0] }]"
    done
done
