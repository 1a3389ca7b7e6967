# SMADDPG: goal-conditioned local DDPG (flight reward) + central parameters (eqs. 8-9) + Seq2Seq global network
defaults:
  - base_smaddpg
  - _self_
name: smaddpg
lr: 1.0e-3
gamma: 0.95
tau: 0.01
batch_size: 1024
reward_scale: 0.1      # see ddpg.yaml
central_tau: null      # eqs. 8-9's tau (null: tau)
global_lr: 5.0e-4
elite_capacity: 512    # K elite episodes per scale
global_updates: 2      # eq. 10 steps after each round of episodes
global_batch: 256
assign_epsilon: 0.2    # uniform exploration of each pick while training (the pointer collapses after MLE)
rank: relative        # each return against its start group's mean; raw = Alg. 1
start_group: 8
