# MADDPG: decentralised actors, a centralised critic over all the group's masked observations and actions
defaults:
  - base_maddpg
  - _self_
name: maddpg
lr: 1.0e-3
gamma: 0.95
tau: 0.01
batch_size: 1024
# the paper's reward terms (+30 arrival, -20 collision per step) destabilise the critic at scale 1;
# x0.1 is what made the flight controller learn (bench flight, README)
reward_scale: 0.1
# one actor and one critic shared by the group's homogeneous UAVs, as BenchMARL's defaults have it
# (experiment.share_policy_params, share_param_critic): with one team reward (deception) a per-UAV network
# learns only from the episodes in which its own UAV happens to be the closest to the goal
share_params: true
# 128 wide (64 before session 9): the joint critic's residual near the goal is what limited the listener's last metres;
# with 64 MADDPG at N = 1 ended 9.8 m from its goal on average (58%), with 128 and the averaged greedy policy below
# 6.4-7.0 m (82.5-88.7% over three seeds, README). BenchMARL's default is 256.
hidden: 128
# greedy acting (evaluate, render) reads an average of the actor's iterates (AlgoConfig.policy_ema): +9-12 points at
# N = 1 on the same runs, since near a goal the latest actor's actions follow the critic's gradient noise
policy_ema: 0.001
# agent-centric joint critic (MADDPGConfig.ego_critic): slot i's critic input lists its own agent (and its speaker
# channel) first, so the shared critic need not route every agent's inputs by the slot index (identical at N = 1)
ego_critic: true
