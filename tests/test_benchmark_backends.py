"""Tests of the benchmark backends (lasersim.envs.benchmark_backends): same results on any backend and worker count."""

from __future__ import annotations

import signal

import pytest

from lasersim.envs.benchmark_backends import run_tasks, start_ray
from lasersim.envs.benchmark_summary import sorted_results
from lasersim.envs.benchmark_tasks import benchmark_tasks
from lasersim.errors import ConfigError

# a tiny split: 2 train lesions, 1 seed, randomised (the seeded noise is exercised), a short budget
TASKS = benchmark_tasks(["raster_perpendicular"], ["train_1", "train_3"], 1, "train", True, 0.15)


def _timeless(results):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in sorted_results(results, TASKS)]


@pytest.fixture(scope="module")
def local_one():
    calls = []
    results = run_tasks(TASKS, "local", 1, on_result=lambda: calls.append(1))
    assert len(calls) == len(TASKS)
    return _timeless(results)


def test_local_one_and_two_workers_agree(local_one):
    assert all(r["status"] == "ok" for r in local_one)
    assert local_one == _timeless(run_tasks(TASKS, "local", 2))


@pytest.fixture(scope="module")
def ray_local():
    """A local 2-CPU Ray instance for this module (ray.init takes a few seconds)."""
    pytest.importorskip("ray", reason="ray is not installed (pip install 'lasersim[ray]')")
    before = signal.getsignal(signal.SIGTERM)
    ray = start_ray(2)
    assert signal.getsignal(signal.SIGTERM) is before  # ray.init's own handler does not stay
    yield ray
    ray.shutdown()


def test_ray_agrees_with_local(local_one, ray_local):
    results = run_tasks(TASKS, "ray", 2)
    assert ray_local.is_initialized()  # the running session was used, not shut down
    assert _timeless(results) == local_one


def test_unknown_backend_is_named():
    with pytest.raises(ConfigError, match="--backend"):
        run_tasks(TASKS, "slurm", 1)
