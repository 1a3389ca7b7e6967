# the adversary side's learner: the same algorithm config as algo/ddpg
defaults:
  - /algo@_here_: ddpg
  - _self_
