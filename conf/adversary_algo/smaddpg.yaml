# the adversary side's learner: the same algorithm config as algo/smaddpg
defaults:
  - /algo@_here_: smaddpg
  - _self_
