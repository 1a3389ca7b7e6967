# the adversary side's learner: the same algorithm config as algo/smaddpg
defaults:
  - /algo@_here_: smaddpg
  - _self_
# the adversary does not know the goal: its global network picks a landmark once the cooperators have
# flown for a while (their headings are what it reads the goal from), not at the reset
assign_step: 10
