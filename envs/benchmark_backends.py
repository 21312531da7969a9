"""Where ``lasersim benchmark`` runs its tasks: a local process pool, or a Ray cluster.

Both backends take the same :class:`~lasersim.envs.benchmark_tasks.BenchmarkTask` list, run
:func:`~lasersim.envs.benchmark_tasks.run_task` on each in a worker process, call ``on_result``
once per finished task (the progress bar) and return the results in completion order (the
caller sorts them). A task that raises inside its episode returns its error as data; a worker
that dies (a crash, a lost Ray node) becomes that task's error record here, so no backend loses
the other tasks.

- ``local``: :class:`concurrent.futures.ProcessPoolExecutor` with the ``spawn`` context (a fresh
  interpreter per worker: no MuJoCo or OpenGL state inherited by a fork). Workers ignore SIGINT;
  on a termination signal (:mod:`lasersim.signals`) the main process cancels the queue and ends
  the workers before the exception goes on.
- ``ray``: ``ray`` is imported on use (the optional extra ``lasersim[ray]``). ``address`` None
  starts a local instance with ``num_cpus=workers``; ``"auto"`` or ``"ray://HOST:PORT"`` joins a
  running cluster (its own CPUs set the parallelism). A Ray session already initialised in the
  process is used as it is and left running. Each task asks for one CPU (:func:`start_ray`).
"""

from __future__ import annotations

import multiprocessing
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager

from lasersim.envs.benchmark_tasks import BenchmarkTask, run_task, task_key
from lasersim.errors import ConfigError
from lasersim.signals import SIGNALS, raise_if_interrupted

BACKENDS = ("local", "ray")
"""The backend names of ``--backend``."""


def run_tasks(tasks: Sequence[BenchmarkTask], backend: str, workers: int, address: str | None = None,
              on_result: Callable[[], None] = lambda: None) -> list[dict]:
    """Run ``tasks`` on ``backend`` (``"local"`` or ``"ray"``); return their results, in completion order.

    Raises:
        ConfigError: an unknown backend, ray not installed, or a Ray cluster that cannot be reached.
    """
    if backend == "local":
        return run_local(tasks, workers, on_result)
    if backend == "ray":
        return run_ray(tasks, workers, address, on_result)
    raise ConfigError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")


def _failed(task: BenchmarkTask, exc: BaseException) -> dict:
    """The result of a task whose worker failed outside the episode."""
    return {**task_key(task), "status": "error", "error": {"type": type(exc).__name__, "message": str(exc)}}


def _ignore_interrupts() -> None:
    """Pool worker initialiser: SIGINT (a terminal's Ctrl-C reaches the whole group) is the main process's."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def _main_not_inherited() -> Iterator[None]:
    """Spawn workers without re-running the parent's ``__main__`` (multiprocessing's default re-imports it).

    The tasks are lasersim's function and plain data, so a worker never needs the parent's main
    module; re-running it would start the caller's program again in every worker when the script
    has no ``if __name__ == "__main__"`` guard (a hand-written console script, an interactive tool).
    """
    main = sys.modules["__main__"]
    saved = {name: main.__dict__[name] for name in ("__spec__", "__file__") if name in main.__dict__}
    main.__spec__ = None
    main.__dict__.pop("__file__", None)
    try:
        yield
    finally:
        main.__dict__.update(saved)


def run_local(tasks: Sequence[BenchmarkTask], workers: int, on_result: Callable[[], None]) -> list[dict]:
    """Run ``tasks`` on a pool of ``min(workers, len(tasks))`` spawned processes."""
    context = multiprocessing.get_context("spawn")
    results = []
    with ProcessPoolExecutor(max(1, min(workers, len(tasks))), mp_context=context,
                             initializer=_ignore_interrupts) as pool:
        with _main_not_inherited():  # the pool starts its workers on submit
            futures = {pool.submit(run_task, task): task for task in tasks}
        try:
            for future in as_completed(futures):
                try:
                    results.append(future.result())
                except Exception as exc:  # the worker died (BrokenProcessPool) or the result did not pickle
                    raise_if_interrupted()  # unless it is a signal's exception come out wrapped
                    results.append(_failed(futures[future], exc))
                on_result()
        except BaseException:  # a signal or an error of ours: stop the queue and the workers now
            processes = list((getattr(pool, "_processes", None) or {}).values())  # shutdown forgets them
            pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                process.terminate()
            raise
    return results


def _ray():
    try:
        import ray
    except ImportError as exc:
        raise ConfigError(f"--backend ray needs the ray package (pip install 'lasersim[ray]'): {exc}") from exc
    return ray


def start_ray(workers: int, address: str | None = None):
    """``ray.init``: a local instance of ``workers`` CPUs (``address`` None) or the cluster at ``address``; returns ray.

    ``ray.init`` installs its own SIGTERM handler; the handlers in force before it are put back,
    so that lasersim's (:mod:`lasersim.signals`: staged output cleaned up, exit 143) stay.

    Raises:
        ConfigError: ray not installed, or a cluster that cannot be started or joined.
    """
    ray = _ray()
    handlers = {signum: signal.getsignal(signum) for signum in SIGNALS}
    try:
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
        else:
            ray.init(address=address, log_to_driver=False, logging_level="ERROR")
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise ConfigError(f"--ray-address {address}: cannot start or join a Ray cluster: {exc}") from exc
    finally:
        for signum, handler in handlers.items():
            signal.signal(signum, handler)
    return ray


def run_ray(tasks: Sequence[BenchmarkTask], workers: int, address: str | None,
            on_result: Callable[[], None]) -> list[dict]:
    """Run ``tasks`` as Ray tasks of one CPU each, on a new local instance or the cluster at ``address``."""
    ray = _ray()
    started = not ray.is_initialized()
    if started:
        start_ray(workers, address)
    try:
        remote = ray.remote(num_cpus=1)(run_task)
        pending = {remote.remote(task): task for task in tasks}
        results = []
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    task = pending.pop(ref)
                    try:
                        results.append(ray.get(ref))
                    except Exception as exc:  # a worker or node lost: RayTaskError, WorkerCrashedError ...
                        results.append(_failed(task, exc))
                    on_result()
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
        return results
    finally:
        if started:
            ray.shutdown()


__all__ = ["BACKENDS", "run_local", "run_ray", "run_tasks", "start_ray"]
