#!/usr/bin/env bash
# Paper Fig. 10, cooperative communication at N = 6, on the default task reward for every algorithm (MPE's -d, one
# speaker slot per listener):
# - SMADDPG as the paper has it (its global network reads the speaker's goal slots) and without them
#   (algo.global_context=false);
# - a centralised planner given the same information: the right goals read from the speaker's slots, flown by
#   SMADDPG's trained flight controllers (evaluate assign=oracle);
# - MADDPG and DDPG as published (the listeners get the message only), with one slot per listener and with one
#   speaker for every listener (scenario.world.speaker_per_listener=false: the same information, one shared credit);
# - MADDPG in MPE's setting (N = 1: one speaker, one listener);
# - with eq. 18's arrival term in the task reward (scenario=communication_arrival, fig10_arrival/): the one-speaker
#   rows and MADDPG with one slot per listener.
#   bash experiments/fig10.sh           (QUICK=1: seed 0, a short budget, under outputs/quick/)
cd "$(dirname "$0")/.." && . experiments/lib.sh
for s in $SEEDS; do
  train fig10/n6_smaddpg $s scenario=communication algo=smaddpg
  for m in oracle random; do  # the right goals, and a random landmark each, flown by the same controllers
    evaluate fig10/n6_smaddpg $s eval_assign_$m.json assign=$m seed=$EVAL_SEED
  done
  train fig10/n6_smaddpg_no_context $s scenario=communication algo=smaddpg algo.global_context=false
  # without the speaker's slots at Table 1's eq.-10 rates (8 steps a round at lr 1e-3), not a default
  full_only fig10/n6_smaddpg_no_context_fit8 $s scenario=communication algo=smaddpg algo.global_context=false \
    algo.global_updates=8 algo.global_lr=1e-3
  for a in maddpg ddpg; do
    train fig10/n6_$a $s scenario=communication algo=$a
    train fig10/n6_${a}_one_speaker $s scenario=communication algo=$a scenario.world.speaker_per_listener=false
  done
  train fig10/n1_maddpg $s scenario=communication scenario.n_agents=1 algo=maddpg
  # tuning parity: MADDPG's width and parameter average (conf/algo/maddpg.yaml) offered to DDPG
  train fig10/n6_ddpg_maddpg_tuning $s scenario=communication algo=ddpg algo.hidden=128 algo.policy_ema=0.001
  for r in n6_maddpg n1_maddpg n6_ddpg_maddpg_tuning; do  # its latest actor instead of the parameter average it acts with
    evaluate fig10/$r $s eval_latest_actor_heldout.json actor=latest seed=$EVAL_SEED
  done
  # eq. 18's arrival term in the task reward: each algorithm with one speaker, MADDPG also with one slot per listener
  train fig10_arrival/n6_maddpg $s scenario=communication_arrival algo=maddpg
  for a in smaddpg maddpg ddpg; do
    train fig10_arrival/n6_${a}_one_speaker $s scenario=communication_arrival algo=$a \
      scenario.world.speaker_per_listener=false
  done
  train fig10_arrival/n6_smaddpg_no_context_one_speaker $s scenario=communication_arrival algo=smaddpg \
    algo.global_context=false scenario.world.speaker_per_listener=false
done
# the goals told, flown straight with RVO avoidance: what the world allows a listener that knows its goal
scripted "$RESULTS/fig10/scripted_rvo/eval_heldout.json" scenario=communication avoid=rvo seed=$EVAL_SEED
$PY experiments/saturation.py "$POLICIES"/fig10/n6_*/seed* > "$RESULTS/fig10/saturation.md"
$PY experiments/table.py "$RESULTS/fig10"
$PY experiments/table.py "$RESULTS/fig10_arrival"
for m in success reward; do  # the curves, seeds shaded: $RESULTS/fig10/curves_<metric>/aggregate.png
  $PY -m smaddpg_trl.aggregate "$OUT/fig10" metric=$m out="$RESULTS/fig10/curves_$m" > /dev/null
done
