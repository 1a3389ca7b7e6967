#!/usr/bin/env bash
# Collision-free flight: the flight-layer recipe flight=collision_free offered to every algorithm (SMADDPG, MADDPG
# and DDPG in planning and deception, seeds 0-2; SMADDPG in communication, seeds 0-4) beside the same scenarios on
# the paper's recipe (flight=paper), the policy alone at evaluation; the seed-0 SMADDPG planning and deception runs
# also at N = 12 and with moving targets + 8 obstacles; and the classical
# baseline (Hungarian assignment + RVO at 1, 5 and 8 m margins, or short-range repulsion) in every world.
# Then the tables, and communication's paired comparison with the paper's recipe (seeds 0-4 and 0-2).
#   bash experiments/collision_free.sh  (QUICK=1: seed 0, a short budget, under outputs/quick/)
cd "$(dirname "$0")/.." && . experiments/lib.sh
COMM_SEEDS=${COMM_SEEDS:-$([ "${QUICK:-0}" = 1 ] && echo "0 1" || echo "0 1 2 3 4")}
for s in $SEEDS; do
  for a in smaddpg maddpg ddpg; do
    train collision_free/planning_n6_$a $s scenario=planning algo=$a flight=collision_free
    train collision_free/deception_n6_$a $s scenario=deception algo=$a adversary_algo=ddpg flight=collision_free
  done
  evaluate collision_free/planning_n6_maddpg $s eval_latest_actor_heldout.json actor=latest seed=$EVAL_SEED
done
train collision_free/planning_n6_paper 0 scenario=planning algo=smaddpg
for s in $COMM_SEEDS; do
  train collision_free/communication_n6 $s scenario=communication algo=smaddpg flight=collision_free
  train collision_free/communication_n6_paper $s scenario=communication algo=smaddpg
done
for row in planning_n6_smaddpg deception_n6_smaddpg; do
  evaluate collision_free/$row 0 eval_n12.json n_agents=12
  evaluate collision_free/$row 0 eval_moving8.json world=n_obstacles=8,moving_targets=true
done
D=$RESULTS/collision_free/scripted
hard="world=moving_targets=true,n_obstacles=8,max_obstacles=8"
for a in rvo repulse; do
  for sc in planning deception communication; do
    scripted $D/${sc}_n6_$a.json scenario=$sc n_agents=6 avoid=$a
  done
  scripted $D/planning_n12_$a.json scenario=planning n_agents=12 avoid=$a
  scripted $D/planning_n6_moving8_$a.json scenario=planning n_agents=6 avoid=$a $hard
done
for m in 5 8; do
  rvo="avoid=rvo rvo_margin=$m rvo_horizon=15"
  scs="planning deception"; [ $m = 5 ] && scs="$scs communication"
  for sc in $scs; do
    scripted $D/${sc}_n6_rvo_m${m}h15.json scenario=$sc n_agents=6 $rvo
  done
  scripted $D/planning_n12_rvo_m${m}h15.json scenario=planning n_agents=12 $rvo
  scripted $D/planning_n6_moving8_rvo_m${m}h15.json scenario=planning n_agents=6 $rvo $hard
done
$PY experiments/table.py "$RESULTS/collision_free"
keys=success,collisions,collisions_uav,collisions_obstacle,collision_free,min_separation
$PY experiments/table.py paired "$RESULTS/collision_free" communication_n6_paper communication_n6 --keys $keys \
  | tee "$RESULTS/collision_free/communication_n6_paired_s0-4.txt"
$PY experiments/table.py paired "$RESULTS/collision_free" communication_n6_paper communication_n6 --keys $keys \
  --seeds 0,1,2 | tee "$RESULTS/collision_free/communication_n6_paired_s0-2.txt"
$PY experiments/saturation.py "$POLICIES"/collision_free/*/seed* > "$RESULTS/collision_free/saturation.md"
