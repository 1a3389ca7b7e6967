#!/usr/bin/env bash
# Planning, N = 6, on the defaults for every algorithm: success, collision-free success, the assignment's total
# distance over the Hungarian optimum (assign_ratio, beside the nearest-free rule and a random permutation on the
# same layouts) and the flown path over its straight-line bound (path_ratio). Beside the learners: the classical
# pipeline (Hungarian + RVO, scripted) and the hybrid (Hungarian + SMADDPG's learned flight, evaluate
# assign=hungarian). Every file on the held-out evaluation seed too. Then the same on MPE's cooperative-navigation
# task reward (scenario=planning_spread, its own table): eq. 20 toward the nearest target pays DDPG and MADDPG, which
# have no assignment, most for covering too, but flying at the nearest target is a local optimum; the team's coverage
# reward pays coverage directly.
#   bash experiments/planning.sh        (QUICK=1: seed 0, a short budget, under outputs/quick/)
cd "$(dirname "$0")/.." && . experiments/lib.sh
for s in $SEEDS; do
  for a in smaddpg maddpg ddpg; do
    train planning/n6_$a $s scenario=planning algo=$a
  done
  evaluate planning/n6_smaddpg $s eval_assign_hungarian.json assign=hungarian seed=$EVAL_SEED
  evaluate planning/n6_maddpg $s eval_latest_actor_heldout.json actor=latest seed=$EVAL_SEED
  for a in smaddpg maddpg ddpg; do
    train planning_spread/n6_$a $s scenario=planning_spread algo=$a
  done
  evaluate planning_spread/n6_smaddpg $s eval_assign_hungarian.json assign=hungarian seed=$EVAL_SEED
  # DDPG on MPE's reward, still learning at 16000 episodes: Table 1's 30000 (1.9x every other row's budget)
  full_only planning_spread/n6_ddpg_30k $s scenario=planning_spread algo=ddpg trainer.episodes=30000
done
# SMADDPG's probes, seed 0 unless named, not defaults. fit8 is the eq.-10 fit of Table 1's rates (8 steps a round at
# lr 1e-3; seeds 0-2); the elite memory, the credit and the exploration were probed at that fit.
fit8="algo.global_updates=8 algo.global_lr=1e-3"
# probe ROW SEED overrides...: a full_only row, also decoded in the index order alone (assign=index) on the held-out
# seed and on training's evaluation seed 12345: the tables' "in index order" column
probe() {
  [ "${QUICK:-0}" = 1 ] && return
  train "$@"
  evaluate "$1" "$2" eval_assign_index.json assign=index seed=$EVAL_SEED
  evaluate "$1" "$2" eval_assign_index_12345.json assign=index seed=12345
}
for s in $SEEDS; do
  probe planning/n6_smaddpg_fit8 $s scenario=planning algo=smaddpg $fit8
  probe planning/n6_smaddpg_gu1 $s scenario=planning algo=smaddpg algo.global_updates=1  # 1 step a round
done
probe planning/n6_smaddpg_long_global 0 scenario=planning algo=smaddpg trainer.episodes=30000  # Table 1's budget
for k in 128 256 2048 4096; do  # the elite memory from 1/4 to 8x the default's 512 episodes
  probe planning/n6_smaddpg_elite$k 0 scenario=planning algo=smaddpg algo.elite_capacity=$k $fit8
done
probe planning/n6_smaddpg_gu2 0 scenario=planning algo=smaddpg algo.global_lr=1e-3  # 2 steps at Table 1's lr
probe planning/n6_smaddpg_global2_lr2.5e-4 0 scenario=planning algo=smaddpg algo.global_lr=2.5e-4
# 4 and 16 rollouts a start state, uniform training picks at 0.3
for o in sg4:start_group=4 sg16:start_group=16 eps0.3:assign_epsilon=0.3; do
  probe planning/n6_smaddpg_${o%%:*} 0 scenario=planning algo=smaddpg algo.${o#*:} $fit8
done
# MADDPG on MPE's reward with Lowe et al.'s pre-tanh action penalty (its actor saturates without), and at 30000 episodes
full_only planning_spread/n6_maddpg_reg 0 scenario=planning_spread algo=maddpg algo.action_reg=0.001
full_only planning_spread/n6_maddpg_30k 0 scenario=planning_spread algo=maddpg trainer.episodes=30000
scripted "$RESULTS/planning/scripted_rvo/eval_heldout.json" scenario=planning avoid=rvo seed=$EVAL_SEED
scripted "$RESULTS/planning/scripted_rvo/eval.json" scenario=planning avoid=rvo
$PY experiments/saturation.py "$POLICIES"/planning/*/seed* > "$RESULTS/planning/saturation.md"
$PY experiments/saturation.py "$POLICIES"/planning_spread/*/seed* > "$RESULTS/planning_spread/saturation.md"
$PY experiments/table.py "$RESULTS/planning"
$PY experiments/table.py "$RESULTS/planning_spread"
