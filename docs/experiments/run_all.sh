#!/usr/bin/env bash
# Every run behind docs/results.md, in the order they were made. Each `rrcc train`
# trains 10 seeds (5 for the arm8 ablations) in parallel processes and writes
# runs/<name>/ (summary.json, curve.png, per-seed CSVs and checkpoints).
# On this project's 2-core machine the whole script takes about 25 minutes.
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=${RUNS:-runs}
train() { name=$1; shift; [ -f "$runs/$name/summary.json" ] || rrcc train "$@" --out "$runs/$name"; }

# The paper's experiments: coarse coding (rrcc's defaults) against the regular grid.
train rod_maze        rod_maze --seeds 10 --decisions 30000
train rod_maze-grid   rod_maze --seeds 10 --decisions 30000 --coding grid
train arm3            arm3 --seeds 10 --decisions 40000
train arm3-grid       arm3 --seeds 10 --decisions 40000 --coding grid
train arm4            arm4 --seeds 10 --decisions 30000
train arm4-grid       arm4 --seeds 10 --decisions 30000 --coding grid
train arm8            arm8 --seeds 10 --decisions 40000 --rerun path.rrd
train arm8-grid       arm8 --seeds 10 --decisions 40000 --coding grid

# arm8 with the paper's settings taken literally: stop at the contact, T = 0.4 constant.
train arm8-paper      docs/experiments/arm8_paper.toml --seeds 10 --decisions 40000

# arm8: each of rrcc's changes taken away or varied alone (5 seeds each).
train arm8-no-floor   arm8 --seeds 5 --decisions 40000 --width-floor 0
train arm8-constant-T arm8 --seeds 5 --decisions 40000 --temperature-end none
train arm8-stop       docs/experiments/arm8_paper.toml --seeds 5 --decisions 40000 --temperature-end 0.1 --anneal-decisions 40000 --width-floor 0.01
train arm8-sarsa      arm8 --seeds 5 --decisions 40000 --rule sarsa
train arm8-literal    arm8 --seeds 5 --decisions 40000 --update literal
train arm8-dynamic    arm8 --seeds 5 --decisions 40000 --motion dynamic
train rod_maze-floor  rod_maze --seeds 10 --decisions 30000 --width-floor 0.01

# Plots for docs/results.md.
mkdir -p docs/img
for t in rod_maze arm3 arm4 arm8; do
  rrcc compare "$runs/$t" "$runs/$t-grid" --labels "random coarse coding" "regular grid" --out "docs/img/curve_$t.png"
done
rrcc compare "$runs/arm8" "$runs/arm8-paper" --labels "rrcc defaults" "paper's settings" --out docs/img/curve_arm8_paper.png
rrcc plot-q "$runs/arm8" --dims 1 5 --out docs/img/q_arm8_random.png
rrcc plot-q "$runs/arm8-grid" --dims 1 5 --out docs/img/q_arm8_grid.png
rrcc plot-path "$runs/arm8/seed_1/path.rrd" --out docs/img/arm8_learned_path.png
python docs/experiments/table.py "$runs"/rod_maze "$runs"/rod_maze-grid "$runs"/arm3 "$runs"/arm3-grid \
  "$runs"/arm4 "$runs"/arm4-grid "$runs"/arm8 "$runs"/arm8-grid "$runs"/arm8-paper "$runs"/arm8-no-floor \
  "$runs"/arm8-constant-T "$runs"/arm8-stop "$runs"/arm8-sarsa "$runs"/arm8-literal "$runs"/arm8-dynamic \
  "$runs"/rod_maze-floor
