#!/usr/bin/env bash
# Fig. 11 (communication, N alternating 6/12 every 300 episodes): bash experiments/alternate.sh [SEEDS="0"]
set -euo pipefail
SEEDS=${1:-0}; PY=${PY:-.venv/bin/python}
for s in $SEEDS; do
  for a in smaddpg ddpg; do
    d=outputs/exp/communication_alt/$a/seed$s
    [ -f "$d/checkpoints/last.pt" ] || $PY -m smaddpg_trl.train scenario=communication algo=$a \
      schedule=alternate_6_12 seed=$s trainer.progress=false hydra.run.dir=$d
    for n in 6 12; do
      $PY -m smaddpg_trl.evaluate run_dir=$d episodes=1000 n_agents=$n out=eval_n$n.json | tail -n 1
    done
  done
done
