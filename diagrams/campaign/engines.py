"""Where a campaign's trials run: local processes (the default) or a Ray cluster (the optional 'ray' extra).

Both take a picklable ``func`` and its items and yield ``func(item)`` as each finishes; closing the generator
(the campaign done, an error, a stop signal) stops every trial still running and leaves no process behind.
"""

import os
import signal
from collections.abc import Callable, Iterable, Iterator

from diagrams import runner

ENGINES = ("local", "ray")


def local(func: Callable, items: Iterable, jobs: int) -> Iterator:
    """``jobs`` spawned processes on this machine (this process itself when ``jobs`` is 1)."""
    yield from runner.run_parallel(func, items, jobs)


def import_ray():
    """Ray, quiet and offline (no usage report, no dashboard); a clear error where the extra is missing."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    try:
        import ray
    except ImportError:
        raise ValueError(
            "--engine ray: Ray is not installed; allowed: install the 'ray' extra (pip install -e '.[ray]')"
        ) from None
    return ray


def ray(func: Callable, items: Iterable, jobs: int, address: str | None, on_lost: Callable) -> Iterator:
    """Every item as a Ray task of one CPU: on a Ray started here with ``jobs`` CPUs, or on the cluster at
    ``address``. A task whose worker was lost (its process or node died) is retried once by Ray, then
    yields ``on_lost(item, message)``."""
    ray = import_ray()
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    quiet = {"logging_level": "warning", "log_to_driver": False}
    if address:
        ray.init(address=address, **quiet)
    else:
        ray.init(num_cpus=jobs, include_dashboard=False, **quiet)
    for s, handler in handlers.items():  # ours, not Ray's: a stop signal ends the campaign the same way
        signal.signal(s, handler)
    pending: dict = {}
    try:
        task = ray.remote(num_cpus=1, max_retries=1)(func)
        pending = {task.remote(item): item for item in items}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)  # short waits: signals get in
            for ref in done:
                item = pending.pop(ref)
                try:
                    yield ray.get(ref)
                except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError,
                        ray.exceptions.TaskCancelledError, ray.exceptions.RayTaskError) as e:  # fmt: skip
                    yield on_lost(item, f"{type(e).__name__}: {' '.join(str(e).split())[:300]}")
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        ray.shutdown()
