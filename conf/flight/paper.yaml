# @package _global_
# The default: the paper's reward and training, nothing added (`FlightConfig`'s defaults). An empty choice rather
# than `flight: null` so that a sweep can list it: -m flight=paper,collision_free.
