# independent DDPG learners: local critic, task reward, each UAV's goal is its nearest target
defaults:
  - base_ddpg
  - _self_
name: ddpg
lr: 1.0e-3
gamma: 0.95
tau: 0.01
batch_size: 1024
# the paper's reward terms (+30 arrival, -20 collision per step) destabilise the critic at scale 1;
# x0.1 is what made the flight controller learn (bench flight, README)
reward_scale: 0.1
