"""``ckm replay``'s work: a flight log's perception and controller run again, open loop, through the same
experiment code, against the logged camera frames and slider statuses; the commands they compute set
beside the logged ones.

The logged scenario (its attachment) builds the diagram, updated by ``--scenario-text``; the experiment's
``replay`` hook builds and runs it on the replay station (``diagrams/stations/replay.py``) and writes its
own log, ``OUT/replay.mcap``, with the same recorder. A simulated, lossless log replays to the very
commands it holds.
"""

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

from ckm_drake import flight_log
from ckm_drake.flight_log.reader import FlightLog, LogError
from diagrams.stations.replay import Replay

NEEDED = (flight_log.SLIDER_STATUS, flight_log.SLIDER_COMMAND, flight_log.FRAME)


def open_log(path, experiment_names) -> FlightLog:
    """The log, checked for what a replay needs (LogError, one line, where it lacks it)."""
    log = FlightLog(path)
    run = log.run
    name = run.get("experiment")
    if name not in experiment_names:
        raise LogError(
            f"{path}: a log of experiment {name!r}; ckm replay takes {', '.join(experiment_names)}"
        )
    for key in ("case", "seed", "clock", "status_period", "camera_period", "control_period"):
        if key not in run:
            raise LogError(f"{path}: its run record has no {key!r}")
    if "scenario.yaml" not in log.attachments:
        raise LogError(f"{path}: no scenario.yaml attached")
    log.require(NEEDED, "a replay")
    return log


def replay_inputs(log: FlightLog) -> Replay:
    """What the replay station plays: the statuses and the frames (decoded when the replay takes them)."""
    run = log.run
    status = log.json(flight_log.SLIDER_STATUS)
    initial = next((m["image_time"] for m in log.json(flight_log.FRAME) if m.get("initial")), -math.inf)
    return Replay(
        status_times=[m["t"] for m in status],
        status_values=[m["positions_m"] for m in status],
        status_period=run["status_period"],
        status_unrestricted=run["clock"] == "simulated",
        frames=[(f.t, f.image_time, f.load) for f in log.frames()],
        frame_initial_time=initial,
        camera_period=run["camera_period"],
        depth=flight_log.DEPTH in log.topics,
    )


def end_time(log: FlightLog) -> float:
    return max(m["t"] for m in log.json(flight_log.SLIDER_COMMAND))


@dataclasses.dataclass
class Comparison:
    times: np.ndarray
    logged: np.ndarray
    replayed: np.ndarray

    @property
    def difference(self) -> np.ndarray:
        return np.abs(self.replayed - self.logged).max(axis=1) if len(self.times) else np.zeros(0)

    def summary(self) -> dict:
        d = self.difference
        parted = np.flatnonzero(d > 0)
        return {
            "commands_compared": len(self.times),
            "max_command_difference": float(d.max()) if len(d) else None,
            "first_divergence_time_s": float(self.times[parted[0]]) if len(parted) else None,
        }

    def write_csv(self, path: Path) -> None:
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(
                ["t_s", *(f"logged_{k}" for k in range(9)), *(f"replayed_{k}" for k in range(9)), "diff_m"]
            )
            for t, a, b, d in zip(self.times, self.logged, self.replayed, self.difference, strict=True):
                w.writerow([repr(float(t)), *map(repr, a.tolist()), *map(repr, b.tolist()), repr(float(d))])


def compare(logged: FlightLog, replayed: FlightLog, topic: str = flight_log.SLIDER_COMMAND) -> Comparison:
    """The set-points at the instants both logs have (the same events: the same control period)."""
    a = {round(m["t"] * 1e9): m for m in logged.json(topic)}
    b = {round(m["t"] * 1e9): m for m in replayed.json(topic)}
    common = sorted(set(a) & set(b))
    return Comparison(
        np.array([a[k]["t"] for k in common]),
        np.array([a[k]["setpoints_m"] for k in common]).reshape(-1, 9),
        np.array([b[k]["setpoints_m"] for k in common]).reshape(-1, 9),
    )
