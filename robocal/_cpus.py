"""The CPUs this process may really use, and BLAS thread pools sized to them.

A container or CI job often sees every core of its host (``os.cpu_count()``) while its affinity
mask or its cgroup CPU quota grants it two. OpenBLAS and OpenMP then start a thread per host core,
and on the small matrices robocal multiplies those threads contend for the granted cores (2-10x
slower, measured on small products with 2 threads on a loaded 2-core machine). This module uses the
standard library only, so the launcher can size the pools before numpy is imported.
"""

from __future__ import annotations

import math
import os

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def _cgroup_quota(root: str = "/sys/fs/cgroup") -> float | None:
    """CPUs granted by the cgroup quota (v2 ``cpu.max`` or v1 ``cpu.cfs_quota_us``), None if none."""
    try:
        with open(os.path.join(root, "cpu.max")) as f:
            quota, period = f.read().split()[:2]
        return None if quota == "max" else int(quota) / int(period)
    except (OSError, ValueError):
        pass
    try:
        with open(os.path.join(root, "cpu", "cpu.cfs_quota_us")) as f:
            quota = int(f.read())
        with open(os.path.join(root, "cpu", "cpu.cfs_period_us")) as f:
            period = int(f.read())
        return None if quota <= 0 or period <= 0 else quota / period
    except (OSError, ValueError):
        return None


def usable_cpus(root: str = "/sys/fs/cgroup") -> int:
    """The CPUs this process may use: the smallest of the machine's count, its affinity mask and
    its cgroup quota (rounded up), at least 1."""
    counts = [os.cpu_count() or 1]
    if hasattr(os, "sched_getaffinity"):
        counts.append(len(os.sched_getaffinity(0)))
    quota = _cgroup_quota(root)
    if quota is not None:
        counts.append(math.ceil(quota))
    return max(1, min(counts))


def cap_blas_threads(threads: int | None = None, environ=os.environ) -> int:
    """Set the BLAS/OpenMP thread variables that the user has not set to ``threads`` (default:
    :func:`usable_cpus`), for libraries loaded after this call; returns the number used."""
    n = usable_cpus() if threads is None else max(1, int(threads))
    for name in BLAS_THREAD_VARIABLES:
        environ.setdefault(name, str(n))
    return n
