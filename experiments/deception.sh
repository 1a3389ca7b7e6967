#!/usr/bin/env bash
# Table 3 (deception cross-play): bash experiments/deception.sh [N=6] [SEEDS="0"]
set -euo pipefail
N=${1:-6}; SEEDS=${2:-0}; PY=${PY:-.venv/bin/python}
for s in $SEEDS; do
  for a in smaddpg ddpg; do
    d=outputs/exp/deception_n$N/$a/seed$s
    [ -f "$d/checkpoints/last.pt" ] || $PY -m smaddpg_trl.train scenario=deception algo=$a adversary_algo=ddpg \
      scenario.n_agents=$N seed=$s trainer.progress=false hydra.run.dir=$d
  done
  for a in smaddpg ddpg; do            # our side a, against each run's adversary
    for b in smaddpg ddpg; do
      $PY -m smaddpg_trl.evaluate run_dir=outputs/exp/deception_n$N/$a/seed$s \
        adversary=outputs/exp/deception_n$N/$b/seed$s episodes=1000 out=eval_vs_$b.json | tail -n 1
    done
  done
done
