"""The 3D world outside TorchRL: a PettingZoo `ParallelEnv` (`smaddpg_trl.interop.pettingzoo`, optional extra
``pettingzoo``) and Gymnasium environments (`smaddpg_trl.interop.gym`, registered as ``smaddpg_trl/<Scenario>-v0``
when ``smaddpg_trl`` is imported)."""
