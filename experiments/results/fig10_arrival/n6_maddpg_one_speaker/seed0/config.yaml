seed: 0
device: cpu
resume: auto
scenario:
  name: communication
  n_agents: 6
  max_agents: null
  assign_step: 1
  world:
    speaker_per_listener: false
    arrival_reward: true
algo:
  name: maddpg
  lr: 0.001
  gamma: 0.95
  tau: 0.01
  batch_size: 1024
  hidden: 128
  depth: 2
  reward_scale: 0.1
  sigma_init: 0.3
  sigma_end: 0.05
  buffer_size: 200000
  max_grad_norm: null
  share_params: true
  backend: auto
  policy_ema: 0.001
  action_reg: 0.0
  ego_critic: true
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
  backend: auto
  policy_ema: null
  action_reg: 0.0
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
  compile_env: null
  threads: 1
flight:
  teacher: none
  teacher_label: greedy
  teacher_envs: 0.5
  teacher_margin: 1.0
  teacher_horizon: 10.0
  intervention_cost: 0.0
  near_miss_priority: 1.0
  algo:
    teacher_weight: 0.0
    teacher_intervention_weight: 1.0
  adversary_algo:
    teacher_weight: 0.0
    teacher_intervention_weight: 1.0
out_dir: null
