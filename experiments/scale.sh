#!/usr/bin/env bash
# Policies at any scale, evaluated zero-shot at N = 3, 6, 9, 12, 18 and 24 on the held-out evaluation seed (slots
# beyond the trained ones start from the central parameters θ_N):
#   - Table 3's SMADDPG-vs-DDPG deception runs and planning's SMADDPG runs, trained at N = 6: eval_n<N>.json;
#   - planning beside them: the hybrid (Hungarian + the same run's flight, eval_n<N>_assign_hungarian.json), the
#     collision-free SMADDPG runs (eval_n<N>_heldout.json) and the classical pipeline (Hungarian + RVO, scripted:
#     $RESULTS/scale/scripted_rvo/planning_n<N>.json);
#   - Fig. 11's SMADDPG communication runs, trained with N alternating 6 and 12: eval_n<N>_heldout.json;
#   - the baselines, whose one network shared by a group's UAVs is scale-free, at N = 3, 12 and 24: the
#     DDPG-vs-DDPG deception runs, planning's DDPG and MADDPG runs, Fig. 11's MADDPG and DDPG runs.
# Trains those runs first where table3.sh, planning.sh, collision_free.sh and fig11.sh have not.
#   bash experiments/scale.sh           (QUICK=1: a short budget, under outputs/quick/)
cd "$(dirname "$0")/.." && . experiments/lib.sh
N="3 6 9 12 18 24"
for s in $SEEDS; do
  train table3/n6_smaddpg_vs_ddpg $s scenario=deception scenario.n_agents=6 algo=smaddpg adversary_algo=ddpg
  train planning/n6_smaddpg $s scenario=planning algo=smaddpg
  train collision_free/planning_n6_smaddpg $s scenario=planning algo=smaddpg flight=collision_free
  train fig11/alternate_6_12_smaddpg $s scenario=communication schedule=alternate_6_12 algo=smaddpg
  for n in $N; do
    evaluate table3/n6_smaddpg_vs_ddpg $s eval_n$n.json n_agents=$n seed=$EVAL_SEED
    evaluate planning/n6_smaddpg $s eval_n$n.json n_agents=$n seed=$EVAL_SEED
    evaluate planning/n6_smaddpg $s eval_n${n}_assign_hungarian.json n_agents=$n assign=hungarian seed=$EVAL_SEED
    evaluate collision_free/planning_n6_smaddpg $s eval_n${n}_heldout.json n_agents=$n seed=$EVAL_SEED
    evaluate fig11/alternate_6_12_smaddpg $s eval_n${n}_heldout.json n_agents=$n seed=$EVAL_SEED
  done
  train table3/n6_ddpg_vs_ddpg $s scenario=deception scenario.n_agents=6 algo=ddpg adversary_algo=ddpg
  for a in ddpg maddpg; do
    train planning/n6_$a $s scenario=planning algo=$a
    train fig11/alternate_6_12_$a $s scenario=communication schedule=alternate_6_12 algo=$a
  done
  for n in 3 12 24; do
    evaluate table3/n6_ddpg_vs_ddpg $s eval_n$n.json n_agents=$n seed=$EVAL_SEED
    for a in ddpg maddpg; do
      evaluate planning/n6_$a $s eval_n$n.json n_agents=$n seed=$EVAL_SEED
      evaluate fig11/alternate_6_12_$a $s eval_n${n}_heldout.json n_agents=$n seed=$EVAL_SEED
    done
  done
done
for n in $N; do
  scripted "$RESULTS/scale/scripted_rvo/planning_n$n.json" scenario=planning n_agents=$n avoid=rvo seed=$EVAL_SEED
done
for a in table3 planning collision_free fig11 scale; do
  $PY experiments/table.py "$RESULTS/$a" | grep -E "eval_n[0-9]+|scripted_rvo" || true
done
