#!/usr/bin/env bash
# Every run behind docs/results.md: two sweeps (docs/experiments/paper.toml and
# ablations.toml; each unit is one seed of one row), then the figures. Each sweep
# writes its table to $runs/<sweep>/results.md; running this again resumes
# (finished units are skipped, interrupted ones continue from their checkpoints).
# On this project's 2-core machine the whole script takes about 25 minutes;
# add --ray HEAD:6379 to the two sweeps to run them on a Ray cluster instead.
# The 15k/100k block (fewer decisions; docs/results.md, "Learning in fewer decisions")
# takes about 25 minutes more under load.
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=${RUNS:-runs}
train() { name=$1; shift; [ -f "$runs/$name/summary.json" ] || rrcc train "$@" --out "$runs/$name"; }
# The arm16 and arm32 rows made before 24 December had the paper's T_s = T_a = 200, K = 40 and no traces as
# defaults; above 8 joints the defaults now grow with N (docs/results.md, "Features, sweeps and traces follow N"),
# so those rows state them ($n8, and --trace-decay 0 where a row sets no λ of its own).
n8="--state-features 200 --action-features 200 --sweeps 40"
n8_set="state_features=200 action_features=200 sweeps=40"

rrcc sweep docs/experiments/paper.toml --out "$runs/paper"
rrcc sweep docs/experiments/ablations.toml --out "$runs/ablations"
rrcc sweep docs/experiments/defaults.toml --out "$runs/defaults"

# Fewer decisions: 15,000-decision arm8 runs (4 seeds each unless named -10), the
# levers of AgentConfig alone and together (docs/results.md, "Learning in fewer decisions").
train arm8-15k                     arm8 --seeds 4 --decisions 15000 --anneal-decisions 40000
train arm8-15k-anneal15k           arm8 --seeds 4 --decisions 15000 --anneal-decisions 15000
train arm8-15k-anneal10k           arm8 --seeds 4 --decisions 15000 --anneal-decisions 10000
train arm8-15k-fast-10             arm8 --seeds 10 --decisions 15000 --anneal-decisions 15000 --temperature-end 0.05
train arm8-15k-fast-p015-10        arm8 --seeds 10 --decisions 15000 --anneal-decisions 15000 --temperature-end 0.05 --sensitivity 0.15
train arm8-15k-fast10k             arm8 --seeds 4 --decisions 15000 --anneal-decisions 10000 --temperature-end 0.05
train arm8-15k-replay2             arm8 --seeds 4 --decisions 15000 --replay 2 --anneal-decisions 40000
train arm8-15k-replay16            arm8 --seeds 4 --decisions 15000 --replay 16 --anneal-decisions 40000
train arm8-15k-replay16-anneal15k  arm8 --seeds 4 --decisions 15000 --replay 16 --anneal-decisions 15000
train arm8-15k-backward            arm8 --seeds 4 --decisions 15000 --replay-backward 1 --anneal-decisions 40000
train arm8-15k-backward-anneal15k  arm8 --seeds 4 --decisions 15000 --replay-backward 1 --anneal-decisions 15000
train arm8-15k-fast-replay1        arm8 --seeds 4 --decisions 15000 --anneal-decisions 15000 --temperature-end 0.05 --replay 1
# arm16, one seed each: the schedule over the whole 100k budget with arm8's p = 0.3, and p halved
# for twice the joints. (The rod's runs state its settings then: p 0.6, K 15, no width floor.)
train arm16-100k-fast              arm16 --seeds 1 --decisions 100000 --anneal-decisions 100000 --temperature-end 0.05 --sensitivity 0.3 $n8 --trace-decay 0
train arm16-100k-fast-p015         arm16 --seeds 1 --decisions 100000 --anneal-decisions 100000 --temperature-end 0.05 --sensitivity 0.15 $n8 --trace-decay 0
train arm16-100k-seed1             arm16 --seeds 1, --decisions 100000 --anneal-decisions 100000 --temperature-end 0.05 --sensitivity 0.15 $n8 --trace-decay 0
train arm32-200k-fast-p0075        arm32 --seeds 1 --decisions 200000 --anneal-decisions 200000 --temperature-end 0.05 --sensitivity 0.075 $n8 --trace-decay 0
train rod_maze-10k-anneal10k       rod_maze --seeds 4 --decisions 10000 --anneal-decisions 10000 --sweeps 15 --width-floor 0
train rod_maze-10k-fast            rod_maze --seeds 4 --decisions 10000 --anneal-decisions 10000 --temperature-end 0.05 --sweeps 15 --width-floor 0

# Choosing the defaults (docs/results.md, "Every bundled task with the defaults"): candidate
# settings on the small tasks, 4 seeds each, every setting stated.
common="--sweeps 40 --width-samples 200 --width-floor 0.01 --temperature 0.4"
for t in arm3 arm4; do
  train "choose-p015-fast-$t" $t --seeds 4 --decisions 20000 $common --sensitivity 0.15 --temperature-end 0.05 --anneal-decisions 15000
done
for t in arm3 rod_maze; do
  train "choose-p06-fast-$t" $t --seeds 4 --decisions 20000 $common --sensitivity 0.6 --temperature-end 0.05 --anneal-decisions 15000
done
for t in rod_maze arm3 arm4 jaco; do
  train "choose-defaults-$t" $t --seeds 4 --decisions 40000 $common --sensitivity 0.6 --temperature-end 0.1 --anneal-decisions 40000
done
train choose-defaults-arm16 arm16 --seeds 1 --decisions 100000 $common --sensitivity 0.15 --temperature-end 0.1 --anneal-decisions 40000 --state-features 200 --action-features 200 --trace-decay 0
rrcc train arm32 --seeds 1 --decisions 200000 --anneal-decisions 40000 $n8 --trace-decay 0 --out "$runs/defaults-arm32"

# The anneal follows the budget (docs/results.md, "The anneal follows the budget"): the defaults with only
# --decisions, held-out seeds 10-19, two at a time; table.py prints the rows.
held=10,11,12,13,14,15,16,17,18,19
train defaults-arm8-15k-held arm8 --decisions 15000 --seeds $held --workers 2
train defaults-rod_maze-10k-held rod_maze --decisions 10000 --seeds $held --workers 2
train defaults-arm3-15k-held arm3 --decisions 15000 --seeds $held --workers 2
train defaults-arm4-15k-held arm4 --decisions 15000 --seeds $held --workers 2
train defaults-arm16-40k-held arm16 --decisions 40000 --seeds $held --workers 2 $n8 --trace-decay 0
python docs/experiments/table.py "$runs"/defaults-*-held

# Features, sweeps and traces follow N (docs/results.md, "Features, sweeps and traces follow N", 24 December):
# the rule's values for arm16 tried on seeds 0-9 at the 40k target, flags stated; then the defaults with only
# --decisions on held-out seeds 10-19 (arm32: about 11 minutes a seed per core).
all10=0,1,2,3,4,5,6,7,8,9
train n16-base arm16 --decisions 40000 --seeds $all10 --workers 2 $n8 --trace-decay 0
train n16-f566-k60 arm16 --decisions 40000 --seeds $all10 --workers 2 --state-features 566 --action-features 566 --sweeps 60 --trace-decay 0
train n16-f566-k60-w09 arm16 --decisions 40000 --seeds $all10 --workers 2 --state-features 566 --action-features 566 --sweeps 60 --trace-decay 0.9
train n16-f566-k60-w08 arm16 --decisions 40000 --seeds $all10 --workers 2 --state-features 566 --action-features 566 --sweeps 60 --trace-decay 0.8
train rule-arm16-40k-held arm16 --decisions 40000 --seeds $held --workers 2
train rule-arm16-40k-more arm16 --decisions 40000 --seeds 20,21,22,23,24,25,26,27,28,29 --workers 2  # 25 December
train rule-arm16-100k arm16 --decisions 100000 --seeds 10 --workers 2  # 25 December: the defaults-table budget
train rule-arm32-200k-held arm32 --decisions 200000 --seeds $held --workers 2
# 25 December: six more held-out arm32 seeds, two runs of three side by side
train rule-arm32-200k-more-a arm32 --decisions 200000 --seeds 20,21,22 --workers 1
train rule-arm32-200k-more-b arm32 --decisions 200000 --seeds 23,24,25 --workers 1
python docs/experiments/table.py "$runs"/n16-* "$runs"/rule-*-held
python docs/experiments/greedy_search.py "$runs/rule-arm32-200k-held" --sweeps 100 400

# Short schedules (docs/results.md, "One short schedule for the small tasks?"): the defaults with
# the anneal matched to a 15k (rod: 10k) budget, then one setting changed.
short() { name=$1; task=$2; d=$3; shift 3; train "$name" $task --decisions $d --anneal-decisions $d "$@"; }
short short-arm3-15k-10 arm3 15000 --seeds 10
short short-arm4-15k arm4 15000 --seeds 4
short short-rod-10k rod_maze 10000 --seeds 4
short short-rod-10k-own rod_maze 10000 --seeds 4 --width-floor 0 --sweeps 15
short short-arm3-15k-floor05 arm3 15000 --seeds 4 --width-floor 0.05
short short-arm3-15k-floor1 arm3 15000 --seeds 4 --width-floor 0.1
short short-arm3-15k-alpha05 arm3 15000 --seeds 4 --alpha 0.05
short short-arm3-15k-sarsa-10 arm3 15000 --seeds 10 --rule sarsa
short short-arm4-15k-sarsa arm4 15000 --seeds 4 --rule sarsa
short short-rod-10k-sarsa rod_maze 10000 --seeds 4 --rule sarsa
short short-arm8-15k-sarsa arm8 15000 --seeds 4 --rule sarsa
# The episode cap (a task file's max_decisions: 500 in the bundled ones; the paper resets only at the goal) at
# 100 and 200, seeds 0-9 (25 December), in task files made from the bundled ones.
mkdir -p "$runs/tasks"
for t in arm3 arm4 rod_maze; do
  d=15000; [ $t = rod_maze ] && d=10000
  for cap in 100 200; do
    sed "s/^max_decisions = 500\b/max_decisions = $cap/" tasks/$t.toml > "$runs/tasks/$t-cap$cap.toml"
    short $t-cap$cap "$runs/tasks/$t-cap$cap.toml" $d --seeds 10
  done
done
python docs/experiments/table.py "$runs"/*-cap100 "$runs"/*-cap200

# Eligibility traces and an optimistic initial Q (docs/results.md, "Eligibility traces"): the same
# short schedules, 10 seeds each; docs/experiments/table.py prints the rows.
short arm3-15k-10 arm3 15000 --seeds 10
short arm4-15k-10 arm4 15000 --seeds 10
short rod-10k-10 rod_maze 10000 --seeds 10
short arm8-15k-10 arm8 15000 --seeds 10
short rod-10k-sarsa-10 rod_maze 10000 --seeds 10 --rule sarsa
for lam in 05 08 09 095; do
  for t in arm3 arm4 arm8; do
    short $t-15k-w$lam-10 $t 15000 --seeds 10 --trace-decay 0.${lam#0}
  done
  short rod-10k-w$lam-10 rod_maze 10000 --seeds 10 --trace-decay 0.${lam#0}
  short rod-10k-s$lam-10 rod_maze 10000 --seeds 10 --trace-decay 0.${lam#0} --rule sarsa
done
short arm3-15k-n08-10 arm3 15000 --seeds 10 --trace-decay 0.8 --no-trace-cut
short arm3-15k-n09-10 arm3 15000 --seeds 10 --trace-decay 0.9 --no-trace-cut
short arm3-15k-s08-10 arm3 15000 --seeds 10 --trace-decay 0.8 --rule sarsa
short arm4-15k-s08-10 arm4 15000 --seeds 10 --trace-decay 0.8 --rule sarsa
short arm3-15k-opt05-w08-10 arm3 15000 --seeds 10 --trace-decay 0.8 --initial-q 0.5
short arm8-15k-fastp015-w08-10 arm8 15000 --seeds 10 --temperature-end 0.05 --sensitivity 0.15 --trace-decay 0.8
short arm4-15k-w09-end005-10 arm4 15000 --seeds 10 --trace-decay 0.9 --temperature-end 0.05
train arm16-20k-a15k-w08 arm16 --seeds 4 --decisions 20000 --anneal-decisions 15000 --trace-decay 0.8 $n8
train arm16-100k-w08-6 arm16 --seeds 6 --decisions 100000 --trace-decay 0.8 --anneal-decisions 40000 $n8
train arm16-30k-a20k arm16 --seeds 4 --decisions 30000 --anneal-decisions 20000 $n8 --trace-decay 0
train arm16-30k-a20k-w08 arm16 --seeds 4 --decisions 30000 --anneal-decisions 20000 --trace-decay 0.8 $n8
train arm32-200k-w08 arm32 --seeds 1 --decisions 200000 --trace-decay 0.8 --anneal-decisions 40000 $n8
# Each task's best lambda above, and its baseline, again on seeds 10-19 and 20-39 (held out:
# chosen on 0-9); the run folders end in -held and -more.
for seed_set in "held 10,11,12,13,14,15,16,17,18,19" "more $(seq -s, 20 39)"; do
  read -r name seeds <<< "$seed_set"
  short arm3-15k-$name arm3 15000 --seeds $seeds
  short arm3-15k-w08-$name arm3 15000 --seeds $seeds --trace-decay 0.8
  short arm4-15k-$name arm4 15000 --seeds $seeds
  short arm4-15k-w095-$name arm4 15000 --seeds $seeds --trace-decay 0.95
  short rod-10k-$name rod_maze 10000 --seeds $seeds
  short rod-10k-s08-$name rod_maze 10000 --seeds $seeds --trace-decay 0.8 --rule sarsa
  short arm8-15k-$name arm8 15000 --seeds $seeds
  short arm8-15k-w09-$name arm8 15000 --seeds $seeds --trace-decay 0.9
done
short arm8-15k-fast-p015-more arm8 15000 --seeds $(seq -s, 10 39) --temperature-end 0.05 --sensitivity 0.15
# arm32 with more features (one seed, 200k decisions each)
train arm32-200k-f400 arm32 --seeds 1 --decisions 200000 --state-features 400 --action-features 400 --anneal-decisions 40000 --sweeps 40 --trace-decay 0
train arm32-200k-w08-f400 arm32 --seeds 1 --decisions 200000 --trace-decay 0.8 --state-features 400 --action-features 400 --anneal-decisions 40000 --sweeps 40
train arm32-200k-w09-f800 arm32 --seeds 1 --decisions 200000 --trace-decay 0.9 --state-features 800 --action-features 800 --anneal-decisions 40000 --sweeps 40
train arm32-200k-w09-f1600 arm32 --seeds 1 --decisions 200000 --trace-decay 0.9 --state-features 1600 --action-features 1600 --anneal-decisions 40000 --sweeps 40
train arm32-200k-w09-f1600-k100 arm32 --seeds 1 --decisions 200000 --trace-decay 0.9 --state-features 1600 --action-features 1600 --sweeps 100 --anneal-decisions 40000
train arm32-200k-w09-f1600-k100-s1to4 arm32 --seeds 1,2,3,4 --workers 2 --decisions 200000 --trace-decay 0.9 --state-features 1600 --action-features 1600 --sweeps 100 --anneal-decisions 40000
python docs/experiments/unused_features.py rod_maze arm3 arm8 arm16 arm32

# The deep-RL peers (extra [peers]; about 30 minutes on one core): docs/results.md, "The deep-RL peers".
# Each invocation writes its own JSON; benchmarks/results/peers_<task>.json holds both of a task's.
if python -c "import stable_baselines3" 2>/dev/null; then
  python benchmarks/peers.py --tasks rod_maze --algos rrcc --decisions 40000 --seeds 0 --threads 1 --rrcc-set anneal_decisions=40000 --json "$runs/peers_rrcc_rod_maze.json"
  python benchmarks/peers.py --tasks arm16 --algos rrcc --decisions 100000 --seeds 0 --threads 1 --rrcc-set anneal_decisions=40000 $n8_set trace_decay=0 --json "$runs/peers_rrcc_arm16.json"
  for t in rod_maze arm16; do
    python benchmarks/peers.py --tasks $t --algos ppo sac --decisions 20000 --seeds 0 --threads 1 --json "$runs/peers_deep_$t.json"
  done
  python benchmarks/peers.py --tasks arm16 --algos sac --decisions 40000 --seeds 0 --threads 1 --json "$runs/peers_sac40_arm16.json"
  # 18 December (about 80 minutes more): each task's best flags, and SAC and PPO on every other bundled task.
  # Each writes benchmarks/results/<name>.json; docs/experiments/peers_table.py prints the table's rows.
  peers() { name=$1; shift; python benchmarks/peers.py "$@" --threads 1 --json "benchmarks/results/$name.json"; }
  peers peers_deep_arm3 --tasks arm3 --algos sac ppo --decisions 15000 --seeds 0
  peers peers_deep_arm4 --tasks arm4 --algos sac ppo --decisions 15000 --seeds 0
  peers peers_deep_arm8 --tasks arm8 --algos ppo sac --decisions 30000 --seeds 0
  peers peers_sac_arm16_seed1 --tasks arm16 --algos sac --decisions 30000 --seeds 1
  peers peers_sac_arm8_seed1 --tasks arm8 --algos sac --decisions 30000 --seeds 1
  peers peers_jaco --tasks jaco --algos rrcc sac ppo --decisions 5000 --eval-every 500 --seeds 0 \
    --rrcc-set anneal_decisions=40000
  peers peers_rrcc_rod_s08 --tasks rod_maze --algos rrcc --decisions 10000 --seeds 0 1 2 3 \
    --rrcc-set anneal_decisions=10000 trace_decay=0.8 rule=sarsa
  peers peers_rrcc_arm3_w08 --tasks arm3 --algos rrcc --decisions 15000 --seeds 0 1 2 3 \
    --rrcc-set anneal_decisions=15000 trace_decay=0.8
  peers peers_rrcc_arm4_w095 --tasks arm4 --algos rrcc --decisions 15000 --seeds 0 1 2 3 \
    --rrcc-set anneal_decisions=15000 trace_decay=0.95
  peers peers_rrcc_arm8_defaults --tasks arm8 --algos rrcc --decisions 40000 --seeds 0 --rrcc-set anneal_decisions=40000
  peers peers_rrcc_arm8_fast --tasks arm8 --algos rrcc --decisions 20000 --seeds 0 1 2 3 \
    --rrcc-set anneal_decisions=15000 temperature_end=0.05 sensitivity=0.15
  peers peers_rrcc_arm8_w09 --tasks arm8 --algos rrcc --decisions 15000 --seeds 0 1 2 3 \
    --rrcc-set anneal_decisions=15000 trace_decay=0.9
  peers peers_rrcc_arm16_a20k_w08 --tasks arm16 --algos rrcc --decisions 30000 --seeds 0 1 2 3 \
    --rrcc-set anneal_decisions=20000 trace_decay=0.8 $n8_set
  peers peers_rrcc_arm16_a20k_w095 --tasks arm16 --algos rrcc --decisions 30000 --seeds 0 1 2 3 \
    --rrcc-set anneal_decisions=20000 trace_decay=0.95 $n8_set
  peers peers_rrcc_arm16_a15k_w09_end005 --tasks arm16 --algos rrcc --decisions 25000 --seeds 0 1 2 3 \
    --rrcc-set anneal_decisions=15000 trace_decay=0.9 temperature_end=0.05 $n8_set
  # 18 December, over seeds (docs/results.md, "Over seeds, with rliable"): rrcc with the defaults and only
  # --decisions on seeds 10-29, SAC and PPO (their defaults) on seeds 10 and up, one JSON per run in
  # benchmarks/results/peers_seeds; then rliable's IQM table and the performance profiles, with the SAC and
  # PPO seeds of the rows above. Under load SAC took 45 minutes a seed on the rod.
  seeded=benchmarks/results/peers_seeds
  mkdir -p $seeded
  one() { name=$1; shift; [ -f "$seeded/$name.json" ] || python benchmarks/peers.py "$@" --threads 1 --json "$seeded/$name.json"; }
  seeds=$(seq 10 29)
  one rrcc_arm8 --tasks arm8 --algos rrcc --decisions 15000 --seeds $seeds
  one rrcc_rod_maze --tasks rod_maze --algos rrcc --decisions 10000 --seeds $seeds
  one rrcc_arm4 --tasks arm4 --algos rrcc --decisions 15000 --seeds $seeds
  one rrcc_arm3 --tasks arm3 --algos rrcc --decisions 15000 --seeds $seeds
  one ppo_arm8_s10 --tasks arm8 --algos ppo --decisions 25000 --seeds 10
  one sac_rod_maze_s10 --tasks rod_maze --algos sac --decisions 10000 --seeds 10
  for s in 10 11 12 13 14; do one ppo_rod_maze_s$s --tasks rod_maze --algos ppo --decisions 10000 --seeds $s; done
  one sac_rod_maze_s11 --tasks rod_maze --algos sac --decisions 10000 --seeds 11
  # The same day, later: dynamic motion on arm8 (rrcc 10 seeds, SAC as many as the session allowed), then SAC
  # to 5 seeds a task on arm3, arm4, arm8 and the rod (docs/results.md, "Dynamic motion" and the table above).
  one rrcc_arm8_dynamic --tasks arm8 --motion dynamic --algos rrcc --decisions 15000 --seeds $(seq 10 19)
  for s in 10 11 12; do one sac_arm8_dynamic_s$s --tasks arm8 --motion dynamic --algos sac --decisions 15000 --seeds $s; done
  for s in 10 11 12 13; do one sac_arm3_s$s --tasks arm3 --algos sac --decisions 15000 --seeds $s; done
  for s in 10 11 12 13; do one sac_arm4_s$s --tasks arm4 --algos sac --decisions 15000 --seeds $s; done
  for s in 10 11 12; do one sac_arm8_s$s --tasks arm8 --algos sac --decisions 15000 --seeds $s; done
  for s in 12 13; do one sac_rod_maze_s$s --tasks rod_maze --algos sac --decisions 10000 --seeds $s; done
  # peers_seeds/sac_arm16_s0.json is SAC seed 0's 40,000-decision run of peers_arm16.json, in a file of its own.
  # 24 December: the defaults' arm16 (features, sweeps and traces following N) against SAC's arm16 seeds, PPO to 5
  # seeds on arm3, arm4 and arm8, and the dynamic mode on the Jaco arm (rrcc 10 seeds, SAC 5), SAC to 5 seeds on dynamic arm8.
  one rrcc_arm16 --tasks arm16 --algos rrcc --decisions 30000 --seeds $(seq 10 19)
  for s in 10 11 12 13; do one ppo_arm3_s$s --tasks arm3 --algos ppo --decisions 15000 --seeds $s; done
  for s in 10 11 12 13; do one ppo_arm4_s$s --tasks arm4 --algos ppo --decisions 15000 --seeds $s; done
  for s in 11 12 13; do one ppo_arm8_s$s --tasks arm8 --algos ppo --decisions 15000 --seeds $s; done
  one rrcc_jaco_dynamic --tasks jaco --motion dynamic --algos rrcc --decisions 3000 --eval-every 250 --seeds $(seq 10 19)
  for s in 10 11 12 13 14; do
    one sac_jaco_dynamic_s$s --tasks jaco --motion dynamic --algos sac --decisions 3000 --eval-every 250 --seeds $s
  done
  for s in 12 13 14; do one sac_arm8_dynamic_s$s --tasks arm8 --motion dynamic --algos sac --decisions 15000 --seeds $s; done
  # 25 December: rrcc to 20 seeds on arm16 and in the dynamic mode (arm8, the Jaco), SAC to 5 seeds on arm16.
  one rrcc_arm16_more --tasks arm16 --algos rrcc --decisions 30000 --seeds $(seq 20 29)
  one rrcc_arm8_dynamic_more --tasks arm8 --motion dynamic --algos rrcc --decisions 15000 --seeds $(seq 20 29)
  one rrcc_jaco_dynamic_more --tasks jaco --motion dynamic --algos rrcc --decisions 3000 --eval-every 250 --seeds $(seq 20 29)
  for s in 10 11 12 13 14 15 16 17; do one sac_arm16_s$s --tasks arm16 --algos sac --decisions 30000 --seeds $s; done
  # 25 December, the dynamic mode's speed side by side (docs/results.md, "Per decision, side by side"): one SAC run
  # pinned to core 0 and, on core 1 for as long as it runs, rrcc seeds from 30 up, one after another; records in
  # benchmarks/results/peers_speed.
  speed=benchmarks/results/peers_speed
  mkdir -p $speed
  side() { task=$1; budget=$2; tag=$3; shift 3
    taskset -c 0 python benchmarks/peers.py --tasks $task --motion dynamic --algos sac --decisions $budget "$@" \
      --seeds 15 --threads 1 --json $speed/sac_$tag.json &
    sac=$!
    s=30
    while kill -0 $sac 2>/dev/null; do
      taskset -c 1 python benchmarks/peers.py --tasks $task --motion dynamic --algos rrcc --decisions $budget "$@" \
        --seeds $s --threads 1 --json $speed/rrcc_${tag}_s$s.json
      s=$((s + 1))
    done
  }
  side arm8 15000 arm8_dynamic
  side jaco 3000 jaco_dynamic --eval-every 250
  python docs/experiments/peers_table.py --speed $speed/*.json
  python docs/experiments/peers_table.py --stats --plot docs/img/peers_profile.png $seeded/*.json \
    benchmarks/results/peers_rod_maze.json benchmarks/results/peers_deep_{arm3,arm4,arm8}.json \
    benchmarks/results/peers_sac_arm8_seed1.json benchmarks/results/peers_sac_arm16_seed1.json
fi

# Real arms in both motion modes (docs/results.md, "Real arms"; an hour or more on 2 cores,
# gymnasium-robotics and metaworld installed under ASSETS as examples/README.md says).
if [ -n "${ASSETS:-}" ]; then bash docs/experiments/real_arms.sh "$runs/real_arms"; fi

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
d="$runs/defaults"
rrcc compare "$d/rod_maze" "$d/arm3" "$d/arm4" "$d/arm8" "$d/jaco" \
  --labels "rod in maze" arm3 arm4 arm8 "Jaco (kinematic)" --out docs/img/curve_defaults.png
rrcc render jaco --path "$d/jaco/seed_0/seed_0" --out docs/img/jaco_greedy_path.png
rrcc render arm16 --path "$d/arm16/seed_0/seed_0" --out docs/img/arm16_greedy_path.png
tr=$runs
rrcc compare "$tr/arm4-15k-10" "$tr/arm4-15k-w095-10" "$tr/arm8-15k-10" "$tr/arm8-15k-w09-10" \
  --labels "arm4, 15k, no traces" "arm4, 15k, Q(0.95)" "arm8, 15k, no traces" "arm8, 15k, Q(0.9)" \
  --out docs/img/curve_traces_arms.png
rrcc compare "$tr/arm3-15k-10" "$tr/arm3-15k-w08-10" "$tr/rod-10k-10" "$tr/rod-10k-s08-10" \
  --labels "arm3, 15k, no traces" "arm3, 15k, Q(0.8)" "rod, 10k, no traces" "rod, 10k, SARSA(0.8)" \
  --out docs/img/curve_traces_arm3_rod.png
cat "$paper/results.md" "$runs/ablations/results.md"
# The 15k/100k block (fewer decisions; docs/results.md, "Learning in fewer decisions")
# takes about 25 minutes more under load.
