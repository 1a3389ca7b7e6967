# @package _global_
# The default: the paper's reward and training, nothing added (flight=paper; flight=collision_free is issue 11's
# recipe). An empty choice rather than `flight: null` so a sweep can list it: -m flight=paper,collision_free.
