"""SMADDPG for multi-UAV task planning in a batched 3D world, on TorchRL."""


def _register_gymnasium() -> None:
    from .interop import register_envs  # lazy entry points: no import of torch or torchrl

    try:
        register_envs()
    except ImportError:  # gymnasium missing: the TorchRL stack works without it
        pass


_register_gymnasium()
