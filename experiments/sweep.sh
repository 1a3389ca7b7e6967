#!/usr/bin/env bash
# The README's sweep: deception N = 6, SMADDPG and DDPG cooperators (DDPG adversary) x seeds 0-2 as one Hydra
# multirun (joblib, 2 jobs at a time; resume=auto continues a crashed sweep), then the aggregate table and figure.
#   bash experiments/sweep.sh           (QUICK=1: a short budget, under outputs/quick/)
cd "$(dirname "$0")/.." && . experiments/lib.sh
DIR=${DIR:-$OUT/sweep/deception_3seeds}
$PY -m smaddpg_trl.train -m hydra/launcher=local seed=0,1,2 algo=smaddpg,ddpg scenario=deception \
  trainer.threads=1 trainer.progress=false $BUDGET hydra.sweep.dir="$DIR" resume=auto
$PY -m smaddpg_trl.aggregate "$DIR"
dest=$RESULTS/sweep/deception_3seeds
mkdir -p "$dest"
cp "$DIR"/aggregate.* "$dest"/
for job in "$DIR"/*/; do
  [ -f "$job/eval.json" ] || continue
  mkdir -p "$dest/$(basename "$job")"
  cp "$job"/eval.json "$job"/metrics.csv "$dest/$(basename "$job")"/
done
