"""Keep freed CPU memory in the process: glibc's malloc thresholds for a batched CPU env (`keep_freed_memory`).

A step at B = 1024 allocates its outputs afresh (observations, rewards, sets: ~40 tensors of 4 KB to 1.5 MB) and
frees the previous step's once a caller drops them. glibc's malloc serves blocks above its mmap threshold
(128 KB, raised on the fly to the largest block freed) with ``mmap`` and gives the top of its heap back to the kernel
whenever more than twice that threshold is free there, so steps touch fresh pages: up to ~930 page faults a
compiled step (0-930 from one process to the next, by the order it allocated in), ~1.5 ms on top of a ~2 ms step on
this project's 2-core VM (measured with ``ru_minflt``; README "World speed", session 32). VMAS's steps, made of small
tensors, fault ~0 times. A fixed mmap threshold of 32 MiB (glibc's most) and a trim threshold of 256 MiB keep those
blocks in the heap for reuse: 0-6 faults a step in every process measured. Blocks above 32 MiB (a large world's
observations) are still mapped afresh. The cost: up to 256 MiB freed at the heap's top stays mapped to the process.

Hand-written because no library sets this for a process: PyTorch's CPU allocator is plain ``posix_memalign``, and
its tuning guide's advice (jemalloc / tcmalloc through ``LD_PRELOAD``) needs a launcher. glibc reads the same
settings from ``MALLOC_MMAP_THRESHOLD_`` / ``MALLOC_TRIM_THRESHOLD_`` at start-up; nothing is changed where a user set
either, preloaded another allocator, or set ``SMADDPG_TRL_MALLOC=off``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc's malloc.h
MMAP_THRESHOLD = 32 << 20  # glibc's largest (HEAP_MAX_SIZE / 2 on 64-bit)
TRIM_THRESHOLD = 256 << 20
_applied: bool | None = None  # the first call's result (mallopt is process-wide: once is enough)


def _skip_reason() -> str | None:
    if os.environ.get("SMADDPG_TRL_MALLOC", "").lower() in ("off", "0", "false", "default"):
        return "SMADDPG_TRL_MALLOC=off"
    for var in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "GLIBC_TUNABLES"):
        if var in os.environ:
            return f"{var} is set"
    preload = os.environ.get("LD_PRELOAD", "")
    if any(name in preload for name in ("jemalloc", "tcmalloc", "mimalloc")):
        return "another allocator is preloaded"
    if not sys.platform.startswith("linux"):
        return "not Linux"
    return None


def keep_freed_memory() -> bool:
    """Set glibc's mmap threshold to 32 MiB and its trim threshold to 256 MiB for this process (once); whether they
    are set. A no-op (False) off glibc, where the user set them or another allocator, or with SMADDPG_TRL_MALLOC=off."""
    global _applied
    if _applied is None:
        _applied = False
        if _skip_reason() is None:
            try:
                libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
                libc.gnu_get_libc_version  # glibc only (musl has a mallopt that does nothing)  # noqa: B018
                _applied = bool(libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(
                    libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
            except (OSError, AttributeError):  # no libc to load, or not glibc: left False
                pass
    return _applied
