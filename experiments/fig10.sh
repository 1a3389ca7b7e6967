#!/usr/bin/env bash
# Paper Fig. 10, cooperative communication at N = 6: SMADDPG, DDPG, and MADDPG and DDPG with one speaker slot per
# listener; MADDPG in MPE's setting (N = 1: one speaker, one listener).
#   bash experiments/fig10.sh           (QUICK=1: seed 0, a short budget, under outputs/quick/)
cd "$(dirname "$0")/.." && . experiments/lib.sh
for s in $SEEDS; do
  train fig10/n6_smaddpg $s scenario=communication algo=smaddpg
  train fig10/n6_ddpg $s scenario=communication algo=ddpg
  train fig10/n6_maddpg_per_listener $s scenario=communication algo=maddpg +scenario.world.speaker_per_listener=true
  train fig10/n6_ddpg_per_listener $s scenario=communication algo=ddpg +scenario.world.speaker_per_listener=true
  train fig10/n1_maddpg $s scenario=communication scenario.n_agents=1 algo=maddpg
done
$PY experiments/table.py "$RESULTS/fig10"
