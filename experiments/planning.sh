#!/usr/bin/env bash
# Planning: success and the assignment's total distance over the Hungarian optimum (assign_ratio, beside the
# nearest-free rule and a random permutation on the same layouts). SMADDPG on the defaults, and with 2 global
# updates a round at lr 5e-4 (24000 episodes at N = 6, 16000 at N = 12).
#   bash experiments/planning.sh        (QUICK=1: seed 0, a short budget, under outputs/quick/)
cd "$(dirname "$0")/.." && . experiments/lib.sh
for s in $SEEDS; do
  train planning/n6_smaddpg $s scenario=planning algo=smaddpg
  train planning/n6_smaddpg_gu2_lr5e-4_e24k $s scenario=planning algo=smaddpg algo.global_updates=2 \
    algo.global_lr=5e-4 trainer.episodes=24000
  train planning/n12_smaddpg_gu2_lr5e-4 $s scenario=planning scenario.n_agents=12 algo=smaddpg \
    algo.global_updates=2 algo.global_lr=5e-4
done
$PY experiments/table.py "$RESULTS/planning"
