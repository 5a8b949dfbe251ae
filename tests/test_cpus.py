"""robocal._cpus: the CPUs granted by the affinity mask and the cgroup quota, and BLAS pools
sized to them without overriding what the user set."""

import os

from robocal import _cpus


def test_cgroup_v2_and_v1_quotas(tmp_path):
    v2 = tmp_path / "v2"
    v2.mkdir()
    (v2 / "cpu.max").write_text("150000 100000\n")
    assert _cpus._cgroup_quota(str(v2)) == 1.5
    assert _cpus.usable_cpus(str(v2)) <= 2  # ceil(1.5)
    (v2 / "cpu.max").write_text("max 100000\n")
    assert _cpus._cgroup_quota(str(v2)) is None
    v1 = tmp_path / "v1"
    (v1 / "cpu").mkdir(parents=True)
    (v1 / "cpu" / "cpu.cfs_quota_us").write_text("300000\n")
    (v1 / "cpu" / "cpu.cfs_period_us").write_text("100000\n")
    assert _cpus._cgroup_quota(str(v1)) == 3.0
    (v1 / "cpu" / "cpu.cfs_quota_us").write_text("-1\n")
    assert _cpus._cgroup_quota(str(v1)) is None
    assert _cpus._cgroup_quota(str(tmp_path / "absent")) is None
    (v2 / "cpu.max").write_text("garbage\n")
    assert _cpus._cgroup_quota(str(v2)) is None


def test_usable_cpus_is_the_smallest_grant(tmp_path):
    (tmp_path / "cpu.max").write_text("100000 100000\n")  # one CPU by quota
    assert _cpus.usable_cpus(str(tmp_path)) == 1
    n = _cpus.usable_cpus(str(tmp_path / "none"))
    assert 1 <= n <= (os.cpu_count() or 1)
    if hasattr(os, "sched_getaffinity"):
        assert n <= len(os.sched_getaffinity(0))


def test_cap_keeps_the_users_settings():
    env = {"OMP_NUM_THREADS": "7"}
    assert _cpus.cap_blas_threads(3, env) == 3
    assert env == {"OMP_NUM_THREADS": "7", "OPENBLAS_NUM_THREADS": "3", "MKL_NUM_THREADS": "3"}
    env = {}
    n = _cpus.cap_blas_threads(environ=env)
    assert set(env.values()) == {str(n)} and n == _cpus.usable_cpus()
