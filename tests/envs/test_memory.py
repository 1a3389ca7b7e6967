"""`envs.memory.keep_freed_memory`: a CPU env's process keeps freed blocks for reuse instead of faulting in fresh pages.

Each case runs in a fresh interpreter (malloc's state is the process's): it allocates and fills the tensors of a
step-like pattern (six 1 MiB blocks, all freed, then again) and counts the minor page faults of the last 50 rounds.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

SNIPPET = r"""
import json, resource, sys, torch
from smaddpg_trl.envs import make_env
from smaddpg_trl.envs.memory import keep_freed_memory
make_env("deception", num_envs=2, n_agents=2, max_agents=2)  # a CPU env applies it
def rounds(n):
    for _ in range(n):
        blocks = [torch.ones(256 * 1024) for _ in range(6)]  # 1 MiB each, filled (touched)
        del blocks
rounds(20)
f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
rounds(50)
print(json.dumps({"applied": keep_freed_memory(), "faults": resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0}))
"""


def _run(**env) -> dict:
    user = ("MALLOC_", "SMADDPG_TRL_MALLOC", "GLIBC_TUNABLES", "LD_PRELOAD")  # what would turn it off
    clean = {k: v for k, v in os.environ.items() if not k.startswith(user)}
    out = subprocess.run([sys.executable, "-c", SNIPPET], env={**clean, **env}, capture_output=True, text=True,
                         timeout=120, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_cpu_env_keeps_freed_blocks():
    tuned = _run()
    assert tuned["applied"] and tuned["faults"] < 200, tuned
    # 50 rounds x 6 MiB = 76.8k pages were every block fresh: glibc's defaults trim the heap's top each round
    # (~49.6k faults measured), unless a small block placed above them pins it (about 1 run in 7 here): up to 3 runs
    defaults = []
    while len(defaults) < 3 and max(defaults, default=0) <= 10_000:
        default = _run(SMADDPG_TRL_MALLOC="off")
        assert not default["applied"]
        defaults.append(default["faults"])
    assert max(defaults) > 10_000, defaults


def test_user_settings_win(monkeypatch):
    from smaddpg_trl.envs import memory

    for var, value in (("MALLOC_TRIM_THRESHOLD_", "1000"), ("LD_PRELOAD", "/usr/lib/libjemalloc.so.2"),
                       ("SMADDPG_TRL_MALLOC", "off")):
        with monkeypatch.context() as m:
            m.setenv(var, value)
            assert memory._skip_reason() is not None
    with monkeypatch.context() as m:
        for var in ("MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_", "GLIBC_TUNABLES", "SMADDPG_TRL_MALLOC"):
            m.delenv(var, raising=False)
        m.setenv("LD_PRELOAD", "")
        assert memory._skip_reason() is None
