#!/usr/bin/env bash
# Paper Fig. 11, cooperative communication with N alternating 6, 12, 6, ... every 300 episodes (schedule=alternate_6_12):
# SMADDPG, MADDPG and DDPG on the default task reward, one network set for both scales each, evaluated at N = 12
# (eval.json, eval_heldout.json) and N = 6 (eval_n6_heldout.json). The curves mark the switches
# (python -m smaddpg_trl.aggregate <row dir>).
#   bash experiments/fig11.sh           (QUICK=1: seed 0, a short budget, under outputs/quick/)
cd "$(dirname "$0")/.." && . experiments/lib.sh
for s in $SEEDS; do
  for a in smaddpg maddpg ddpg; do
    train fig11/alternate_6_12_$a $s scenario=communication schedule=alternate_6_12 algo=$a
    evaluate fig11/alternate_6_12_$a $s eval_n6_heldout.json n_agents=6 seed=$EVAL_SEED
  done
done
# the goals told, flown straight with RVO avoidance: what the world allows 12 listeners (6: fig10.sh's row)
scripted "$RESULTS/fig11/scripted_rvo/eval_n12_heldout.json" scenario=communication n_agents=12 avoid=rvo seed=$EVAL_SEED
$PY experiments/table.py "$RESULTS/fig11"
for m in success reward; do  # the curves, seeds shaded: $RESULTS/fig11/curves_<metric>/aggregate.png
  $PY -m smaddpg_trl.aggregate "$OUT/fig11" metric=$m out="$RESULTS/fig11/curves_$m" > /dev/null
done
$PY experiments/saturation.py "$POLICIES"/fig11/*/seed* > "$RESULTS/fig11/saturation.md"
