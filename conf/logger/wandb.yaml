# metrics.csv is always written too; without an API key (or network) W&B runs offline: `wandb sync` later
defaults:
  - base_logger
  - _self_
name: wandb
project: smaddpg_trl
mode: auto   # auto | online | offline | disabled
