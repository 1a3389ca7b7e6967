#!/usr/bin/env bash
# Paper Fig. 11, cooperative communication with N alternating 6, 12, 6, ... every 300 episodes (schedule=alternate_6_12):
# one SMADDPG network for both scales, evaluated at N = 12 (eval.json) and N = 6 (eval_n6.json).
#   bash experiments/fig11.sh           (QUICK=1: seed 0, a short budget, under outputs/quick/)
cd "$(dirname "$0")/.." && . experiments/lib.sh
for s in $SEEDS; do
  train fig11/alternate_6_12_smaddpg $s scenario=communication schedule=alternate_6_12 algo=smaddpg
  evaluate fig11/alternate_6_12_smaddpg $s eval_n6.json n_agents=6
done
$PY experiments/table.py "$RESULTS/fig11"
