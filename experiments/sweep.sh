#!/usr/bin/env bash
# The README's sweep: deception N=6, SMADDPG and DDPG cooperators (DDPG adversary), 3 seeds, 2 jobs at a time
# (joblib), then the aggregate table.   bash experiments/sweep.sh [SEEDS=0,1,2] [DIR=multirun/deception_3seeds]
set -euo pipefail
SEEDS=${1:-0,1,2}; DIR=${2:-multirun/deception_3seeds}; PY=${PY:-.venv/bin/python}
$PY -m smaddpg_trl.train -m hydra/launcher=local seed=$SEEDS algo=smaddpg,ddpg scenario=deception \
  trainer.threads=1 trainer.progress=false hydra.sweep.dir=$DIR resume=auto
$PY -m smaddpg_trl.aggregate $DIR
