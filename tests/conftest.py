"""Under pytest-xdist (``make test`` runs ``-n auto --dist worksteal``, at most 4 workers) each worker takes one
intra-op thread, and so do the CLI subprocesses the tests start (they inherit ``OMP_NUM_THREADS``): two workers on two
cores each with two threads would only make the cores contend."""

from __future__ import annotations

import os

if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(int(os.environ["OMP_NUM_THREADS"]))
