# MADDPG: decentralised actors, a centralised critic over all the group's masked observations and actions
defaults:
  - base_maddpg
  - _self_
name: maddpg
lr: 1.0e-3
gamma: 0.95
tau: 0.01
batch_size: 1024
# the paper's reward terms (+30 arrival, -20 collision per step) destabilise the critic at scale 1
reward_scale: 0.1
# one actor and one critic shared by the group's homogeneous UAVs (BenchMARL's default): with one team reward
# (deception) a per-UAV network learns only from the episodes in which its own UAV is the closest to the goal
share_params: true
# 128 wide: the joint critic's residual near the goal limits the listener's last metres (BenchMARL's default: 256)
hidden: 128
# greedy acting (evaluate, render) reads an average of the actor's iterates (AlgoConfig.policy_ema): near a goal
# the latest actor's actions follow the critic's gradient noise
policy_ema: 0.001
# agent-centric joint critic (MADDPGConfig.ego_critic): slot i's critic input lists its own agent first
ego_critic: true
