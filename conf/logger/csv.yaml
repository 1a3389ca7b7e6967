defaults:
  - base_logger
  - _self_
name: csv
