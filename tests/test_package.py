"""`import smaddpg_trl` on an install that lacks an optional package."""

from __future__ import annotations

import subprocess
import sys


def test_the_package_imports_where_gymnasium_is_missing():
    # gymnasium only registers the gym ids: a bare GPU image (experiments/cuda_table.sh) has none, and the world, the
    # bench and the TorchRL stack must import all the same (`sys.modules[name] = None` makes its import fail)
    code = ("import sys; sys.modules['gymnasium'] = None\n"
            "import smaddpg_trl, smaddpg_trl.bench\n"
            "from smaddpg_trl.envs import make_env\n"
            "td = make_env('deception', num_envs=2, n_agents=2, max_agents=2).reset()\n"
            "print(tuple(td['agents', 'observation'].shape[:2]), sys.modules.get('gymnasium'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "(2, 2) None"
