#!/usr/bin/env bash
# Every run behind docs/results.md, in the order they were made. Each `rrcc train`
# trains 10 seeds (5 for the arm8 ablations) in parallel processes and writes
# runs/<name>/ (summary.json, curve.png, per-seed CSVs and checkpoints).
# On this project's 2-core machine the whole script takes about 25 minutes, and the
# 15k/100k block (fewer decisions) about 25 more under load.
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

# Fewer decisions: 15,000-decision arm8 runs (4 seeds each unless named -10), the
# levers of AgentConfig alone and together (docs/results.md, "Learning in fewer decisions").
train arm8-15k                     arm8 --seeds 4 --decisions 15000
train arm8-15k-anneal15k           arm8 --seeds 4 --decisions 15000 --anneal-decisions 15000
train arm8-15k-anneal10k           arm8 --seeds 4 --decisions 15000 --anneal-decisions 10000
train arm8-15k-fast-10             arm8 --seeds 10 --decisions 15000 --anneal-decisions 15000 --temperature-end 0.05
train arm8-15k-fast-p015-10        arm8 --seeds 10 --decisions 15000 --anneal-decisions 15000 --temperature-end 0.05 --sensitivity 0.15
train arm8-15k-fast10k             arm8 --seeds 4 --decisions 15000 --anneal-decisions 10000 --temperature-end 0.05
train arm8-15k-replay2             arm8 --seeds 4 --decisions 15000 --replay 2
train arm8-15k-replay16            arm8 --seeds 4 --decisions 15000 --replay 16
train arm8-15k-replay16-anneal15k  arm8 --seeds 4 --decisions 15000 --replay 16 --anneal-decisions 15000
train arm8-15k-backward            arm8 --seeds 4 --decisions 15000 --replay-backward 1
train arm8-15k-backward-anneal15k  arm8 --seeds 4 --decisions 15000 --replay-backward 1 --anneal-decisions 15000
train arm8-15k-fast-replay1        arm8 --seeds 4 --decisions 15000 --anneal-decisions 15000 --temperature-end 0.05 --replay 1
# arm16, one seed each: the schedule over the whole 100k budget with arm8's p = 0.3, and p halved
# for twice the joints (tasks/arm16.toml's settings since these runs).
train arm16-100k-fast              arm16 --seeds 1 --decisions 100000 --anneal-decisions 100000 --temperature-end 0.05 --sensitivity 0.3
train arm16-100k-fast-p015         arm16 --seeds 1 --decisions 100000 --anneal-decisions 100000 --temperature-end 0.05 --sensitivity 0.15
train arm16-100k-seed1             arm16 --seeds 1, --decisions 100000
train arm32-200k-fast-p0075        arm32 --seeds 1 --decisions 200000 --anneal-decisions 200000 --temperature-end 0.05 --sensitivity 0.075
train rod_maze-10k-anneal10k       rod_maze --seeds 4 --decisions 10000 --anneal-decisions 10000
train rod_maze-10k-fast            rod_maze --seeds 4 --decisions 10000 --anneal-decisions 10000 --temperature-end 0.05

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
python docs/experiments/table.py "$runs"/arm8-15k "$runs"/arm8-15k-anneal15k "$runs"/arm8-15k-anneal10k \
  "$runs"/arm8-15k-fast-10 "$runs"/arm8-15k-fast-p015-10 "$runs"/arm8-15k-fast10k "$runs"/arm8-15k-replay2 \
  "$runs"/arm8-15k-replay16 \
  "$runs"/arm8-15k-replay16-anneal15k "$runs"/arm8-15k-backward "$runs"/arm8-15k-backward-anneal15k \
  "$runs"/arm8-15k-fast-replay1 "$runs"/arm16-100k-fast "$runs"/arm16-100k-fast-p015 "$runs"/arm16-100k-seed1 \
  "$runs"/arm32-200k-fast-p0075 "$runs"/rod_maze-10k-anneal10k "$runs"/rod_maze-10k-fast
