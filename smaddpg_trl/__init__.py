"""SMADDPG for multi-UAV task planning in a batched 3D world, on TorchRL."""


def _register_gymnasium() -> None:
    # lazy entry points: registering costs no import of torch/torchrl; `gymnasium.make("smaddpg_trl/...")` then works
    try:
        from .interop.registration import register_envs
    except ImportError:  # gymnasium missing: the TorchRL stack works without it
        return
    register_envs()


_register_gymnasium()
