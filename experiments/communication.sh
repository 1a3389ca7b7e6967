#!/usr/bin/env bash
# Fig. 10 (communication, N = 6): bash experiments/communication.sh [SEEDS="0"]
set -euo pipefail
SEEDS=${1:-0}; PY=${PY:-.venv/bin/python}
for s in $SEEDS; do
  for a in smaddpg maddpg ddpg; do
    d=outputs/exp/communication_n6/$a/seed$s
    [ -f "$d/checkpoints/last.pt" ] || $PY -m smaddpg_trl.train scenario=communication algo=$a seed=$s \
      trainer.progress=false hydra.run.dir=$d
    $PY -m smaddpg_trl.evaluate run_dir=$d episodes=1000 | tail -n 1
  done
done
