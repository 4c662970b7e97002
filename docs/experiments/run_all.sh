#!/usr/bin/env bash
# Every run behind docs/results.md: two sweeps (docs/experiments/paper.toml and
# ablations.toml; each unit is one seed of one row), then the figures. Each sweep
# writes its table to $runs/<sweep>/results.md; running this again resumes
# (finished units are skipped, interrupted ones continue from their checkpoints).
# On this project's 2-core machine the whole script takes about 25 minutes;
# add --ray HEAD:6379 to the two sweeps to run them on a Ray cluster instead.
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=${RUNS:-runs}

rrcc sweep docs/experiments/paper.toml --out "$runs/paper"
rrcc sweep docs/experiments/ablations.toml --out "$runs/ablations"

# Plots for docs/results.md.
mkdir -p docs/img
paper="$runs/paper"
for t in rod_maze arm3 arm4 arm8; do
  rrcc compare "$paper/$t,coding=random" "$paper/$t,coding=grid" --labels "random coarse coding" "regular grid" \
    --out "docs/img/curve_$t.png"
done
rrcc compare "$paper/arm8,coding=random" "$runs/ablations/arm8-paper" --labels "rrcc defaults" "paper's settings" \
  --out docs/img/curve_arm8_paper.png
rrcc plot-q "$paper/arm8,coding=random/seed_0" --dims 1 5 --out docs/img/q_arm8_random.png
rrcc plot-q "$paper/arm8,coding=grid/seed_0" --dims 1 5 --out docs/img/q_arm8_grid.png
rrcc plot-path "$paper/arm8,coding=random/seed_1/seed_1/path.rrd" --out docs/img/arm8_learned_path.png
cat "$paper/results.md" "$runs/ablations/results.md"
