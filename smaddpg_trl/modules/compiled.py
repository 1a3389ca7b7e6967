"""Inductor's partition hook for the compiled losses, in its own module: importing Inductor costs ~1 s, paid only
by a run that compiles, and Inductor's cache pickles this class by its import path."""

from __future__ import annotations

from torch._functorch.partitioners import default_partition
from torch._inductor.custom_graph_pass import CustomPartitionerFn


class EagerSaves(CustomPartitionerFn):
    """AOTAutograd's ``default_partition``: the compiled forward saves for the backward what eager autograd would."""

    KEEP = ("num_fwd_outputs", "static_lifetime_input_indices", "static_lifetime_input_nodes")

    def __call__(self, gm, joint_inputs, **kwargs):
        return default_partition(gm, joint_inputs, **{k: v for k, v in kwargs.items() if k in self.KEEP})

    def uuid(self):
        return "smaddpg_trl.modules.compiled.EagerSaves.v1"  # part of Inductor's cache key
