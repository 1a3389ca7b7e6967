# python -m smaddpg_trl.train [scenario=...] [algo=...] [schedule=...] [logger=...] [key=value ...]
defaults:
  - base_config
  - scenario: deception
  - algo: smaddpg
  - adversary_algo: ddpg      # the other side's learner (deception only)
  - schedule: fixed
  - logger: csv
  - flight: paper             # flight=collision_free: the collision-free training recipe (conf/flight/)
  - optional flight_scenario: ${flight}_${scenario}   # a scenario's own recipe on top, where one exists
  - _self_

seed: 0
device: cpu
resume: false

trainer:
  # Table 1's E_max is 30000 episodes; 16000 (250 rounds of 64 envs, 10000 local updates) fits a
  # 20-minute budget on 2 CPU cores, and the local flight controller has converged by then.
  episodes: 16000
  num_envs: 64
  checkpoint_every: 2000
  updates_per_step: 1
  warmup_frames: 4096
  progress: true

hydra:
  # .hydra, or .hydra/<date_time> when this directory already has one (resume): never overwrite a run's config
  output_subdir: ${smaddpg_trl_subdir:${hydra.runtime.output_dir}}
  run:
    dir: outputs/${scenario.name}/${algo.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${smaddpg_trl_jobdir:${hydra.job.override_dirname}}  # overrides, hashed past 200 bytes
  job:
    config:
      override_dirname:
        exclude_keys: [trainer.progress, resume]   # a resumed sweep maps onto the same job directories
