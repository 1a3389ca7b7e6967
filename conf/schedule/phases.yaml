# a general schedule: override phases, e.g. schedule.phases='[[3,1000],[6,2000],[12,2000]]' schedule.cycle=false
defaults:
  - base_schedule
  - _self_
name: phases
phases: [[6, 1000]]
cycle: false
