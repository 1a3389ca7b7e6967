"""SMADDPG for multi-UAV task planning in a batched 3D world, on TorchRL."""

try:
    from .interop import register_envs  # the Gymnasium ids, as lazy entry points: no import of torch or torchrl

    register_envs()
except ImportError:  # gymnasium missing: the TorchRL stack works without it
    pass
