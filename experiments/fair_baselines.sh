#!/usr/bin/env bash
# The README's issue-9 tables: deception's four Table 3 pairings, communication (SMADDPG / MADDPG / DDPG,
# MADDPG at MPE's N=1), planning's assignment gap. Each run trains into outputs/exp9/<name>/seed<S> and
# writes eval.json (1000 greedy episodes, seed 12345) at its end; the cross-play rows are evaluate calls.
#   bash experiments/fair_baselines.sh [SEEDS="0"] [N=6]
# Two at a time on a 2-core machine: run two copies with different SEEDS, or prefix PAR=1 to background
# each training (trainer.threads=1).
set -euo pipefail
SEEDS=${1:-0}; N=${2:-6}; PY=${PY:-.venv/bin/python}
train() {  # train NAME overrides...
  local name=$1; shift
  local d=outputs/exp9/$name/seed$s
  [ -f "$d/eval.json" ] || $PY -m smaddpg_trl.train "$@" seed=$s trainer.threads=1 trainer.progress=false \
    hydra.run.dir=$d
}
for s in $SEEDS; do
  for a in smaddpg ddpg; do
    for b in ddpg smaddpg; do
      train deception_n${N}_${a}_vs_${b} scenario=deception scenario.n_agents=$N algo=$a adversary_algo=$b
    done
  done
  # SMADDPG's cooperators against the adversary that learned against DDPG cooperators (it learned to follow)
  $PY -m smaddpg_trl.evaluate run_dir=outputs/exp9/deception_n${N}_smaddpg_vs_ddpg/seed$s \
    adversary=outputs/exp9/deception_n${N}_ddpg_vs_ddpg/seed$s out=eval_vs_ddpg_adversary.json | tail -n 1
  train planning_n${N}_smaddpg scenario=planning scenario.n_agents=$N algo=smaddpg
  train communication_n${N}_smaddpg scenario=communication scenario.n_agents=$N algo=smaddpg
  train communication_n${N}_maddpg scenario=communication scenario.n_agents=$N algo=maddpg
  train communication_n${N}_ddpg scenario=communication scenario.n_agents=$N algo=ddpg
  train communication_n1_maddpg scenario=communication scenario.n_agents=1 algo=maddpg
done
