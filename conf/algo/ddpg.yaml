# independent DDPG learners: local critic, task reward, each UAV's goal is its nearest target
defaults:
  - base_ddpg
  - _self_
name: ddpg
lr: 1.0e-3
gamma: 0.95
tau: 0.01
batch_size: 1024
# the paper's reward terms (+30 arrival, -20 collision per step) destabilise the critic at scale 1
reward_scale: 0.1
# one actor and one critic shared by the group's homogeneous UAVs (BenchMARL's default): with one team reward
# (deception) a per-UAV network learns only from the episodes in which its own UAV is the closest to the goal
share_params: true
