#!/usr/bin/env bash
# Policies at any scale: the seed-0 N = 6 runs of Table 3 (SMADDPG vs DDPG) and of planning (SMADDPG), evaluated
# zero-shot at N = 3, 6, 9, 12, 18 and 24 on the held-out evaluation seed (the slots beyond the trained six start from the central parameters).
# Trains those runs first where table3.sh / planning.sh have not.
#   bash experiments/scale.sh           (QUICK=1: a short budget, under outputs/quick/)
cd "$(dirname "$0")/.." && . experiments/lib.sh
train table3/n6_smaddpg_vs_ddpg 0 scenario=deception scenario.n_agents=6 algo=smaddpg adversary_algo=ddpg
train planning/n6_smaddpg 0 scenario=planning algo=smaddpg
N="3 6 9 12 18 24"
for n in $N; do
  evaluate table3/n6_smaddpg_vs_ddpg 0 eval_n$n.json n_agents=$n seed=$EVAL_SEED
  evaluate planning/n6_smaddpg 0 eval_n$n.json n_agents=$n seed=$EVAL_SEED
done
for row in table3/n6_smaddpg_vs_ddpg:deception_n6_smaddpg_vs_ddpg planning/n6_smaddpg:planning_n6_smaddpg; do
  mkdir -p "$RESULTS/scale/${row#*:}/seed0"
  for n in $N; do cp "$OUT/${row%%:*}/seed0/eval_n$n.json" "$RESULTS/scale/${row#*:}/seed0/"; done
done
$PY experiments/table.py "$RESULTS/scale"
