seed: 0
device: cpu
resume: false
scenario:
  name: communication
  n_agents: 6
  max_agents: null
  assign_step: 1
  world: {}
algo:
  name: ddpg
  lr: 0.001
  gamma: 0.95
  tau: 0.01
  batch_size: 1024
  hidden: 64
  depth: 2
  reward_scale: 0.1
  sigma_init: 0.3
  sigma_end: 0.05
  buffer_size: 200000
  max_grad_norm: null
  share_params: true
adversary_algo:
  name: ddpg
  lr: 0.001
  gamma: 0.95
  tau: 0.01
  batch_size: 1024
  hidden: 64
  depth: 2
  reward_scale: 0.1
  sigma_init: 0.3
  sigma_end: 0.05
  buffer_size: 200000
  max_grad_norm: null
  share_params: true
schedule:
  name: fixed
  phases: []
  cycle: true
logger:
  name: csv
  project: smaddpg_trl
  mode: auto
  entity: null
trainer:
  episodes: 16000
  num_envs: 64
  checkpoint_every: 2000
  updates_per_step: 1
  warmup_frames: 4096
  eval_episodes: 1000
  checkpoint_buffer: true
  progress: false
  compile_env: false
  threads: 1
out_dir: null
