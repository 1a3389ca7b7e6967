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
