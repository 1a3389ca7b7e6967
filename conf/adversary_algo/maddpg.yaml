# the adversary side's learner: the same algorithm config as algo/maddpg
defaults:
  - /algo@_here_: maddpg
  - _self_
