"""One campaign trial in whatever process an engine gives it: the experiment's own run, its figures as a
flat record. An error inside the trial becomes a record with the error (never lost, never raised into the
engine); a stop signal is not an error and goes on up.

What a trial needs once per scenario (the heart's calibration, the plug's start) the driver prepared; what
an experiment keeps per process (the plug's detector) is deterministic, so a trial's result does not depend
on which trials its process ran before it.
"""

import os
import socket
import time
import traceback
from pathlib import Path

from diagrams.campaign.plan import TrialSpec
from diagrams.checks import one_line
from diagrams.experiments import registry
from diagrams.experiments.base import Trial
from diagrams.signals import stop_in


def _flat(metrics: dict, prefix: str = "") -> dict:
    out = {}
    for name, value in metrics.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{name}."))
        elif value is None or isinstance(value, bool | int | float | str):
            out[f"{prefix}{name}"] = value
    return out


def base_record(spec: TrialSpec) -> dict:
    return {
        "key": spec.key,
        "experiment": spec.experiment,
        "variant": spec.variant,
        "case": spec.case,
        "seed": spec.seed,
    }


def _record(spec: TrialSpec, wall: float, *, status: str, success, reason: str, error: str, metrics: dict):
    return base_record(spec) | {
        "status": status,
        "success": success,
        "reason": reason,
        "error": error,
        "metrics": metrics,
        "wall_s": wall,
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "finished_at": time.time(),
    }


def error_record(spec: TrialSpec, error: str, wall: float = 0.0) -> dict:
    """A trial that ended in an error (in the trial, or its worker lost)."""
    return _record(spec, wall, status="error", success=None, reason="error", error=error, metrics={})


def run_spec(args: tuple[TrialSpec, str, dict]) -> dict:
    """Runs the trial ``spec`` with its files in the folder ``out`` (on the machine that runs it) and what
    the driver ``prepared`` for it (the plug's solved starts); returns its record."""
    spec, out, prepared = args
    out_dir = Path(out) / "trials"
    out_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    try:
        experiment = registry.get(spec.experiment)
        trial = Trial(spec.experiment, spec.scenario, spec.case, spec.seed, spec.key)
        metrics = experiment.run_trial(trial, prepared, out_dir)
        success, reason = experiment.judge(spec.case, metrics)
        metrics = {k: v for k, v in metrics.items() if k not in ("success", "reason")}
    except Exception as e:  # noqa: BLE001 - any error is this trial's result, with where it came from
        if (stopped := stop_in(e)) is not None:  # a signal that landed inside a C extension: a stop
            raise stopped from None
        where = traceback.extract_tb(e.__traceback__)[-1]
        return error_record(
            spec,
            f"{type(e).__name__}: {one_line(e)} ({Path(where.filename).name}:{where.lineno})",
            time.perf_counter() - start,
        )
    return _record(spec, time.perf_counter() - start, status="done", success=bool(success), reason=reason,
                   error="", metrics=_flat(metrics))  # fmt: skip
