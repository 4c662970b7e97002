#!/usr/bin/env bash
# docs/results.md, "Real arms": every real arm trained with rrcc's defaults (no [agent]
# table, 40,000 decisions) in both motion modes, then the table.
#   ASSETS=~/rrcc-assets bash docs/experiments/real_arms.sh RUNS
# ASSETS holds gymnasium-robotics and metaworld installed with `pip install --no-deps
# --target ASSETS/gr gymnasium-robotics` and `... --target ASSETS/mw metaworld`
# (examples/README.md). SEEDS_EXAMPLES is the examples' seeds (3 by default: 10 take
# hours on two cores); the bundled two always train 10.
set -euo pipefail
RUNS=${1:-runs}
ASSETS=${ASSETS:-$HOME/rrcc-assets}
SEEDS_EXAMPLES=${SEEDS_EXAMPLES:-3}
export PYTHONPATH="$ASSETS/gr:$ASSETS/mw${PYTHONPATH:+:$PYTHONPATH}"
train() {  # TASK MODE SEEDS
    local name
    name=$(basename "$1" .toml)
    [ "$name" = task ] && name=$(basename "$(dirname "$1")")
    if [ -f "$RUNS/$name-$2/summary.json" ]; then return; fi
    local resume=()
    [ -f "$RUNS/$name-$2/settings.json" ] && resume=(--resume)
    rrcc train "$1" --motion "$2" --seeds "$3" --workers 2 --out "$RUNS/$name-$2" "${resume[@]}" \
        > "$RUNS/$name-$2.log" 2>&1 || echo "$name $2: failed, see $RUNS/$name-$2.log"
}
mkdir -p "$RUNS"
for mode in kinematic dynamic; do
    train jaco_table "$mode" 10
    train manipulator "$mode" 10
done
for mode in kinematic dynamic; do
    for t in pusher_block manipulator_cup sawyer_wall fetch_wall; do
        train "examples/$t/task.toml" "$mode" "$SEEDS_EXAMPLES"
    done
done
python examples/real_arms_table.py "$RUNS" docs/real_arms_rates.txt
