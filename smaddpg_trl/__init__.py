"""SMADDPG for multi-UAV task planning in a batched 3D world, on TorchRL."""


def _register_gymnasium() -> None:
    # lazy entry points: registering costs no import of torch/torchrl; `gymnasium.make("smaddpg_trl/...")` then works
    from .interop.registration import register_envs

    try:
        register_envs()
    except ImportError:  # gymnasium missing: the TorchRL stack works without it
        return


_register_gymnasium()
