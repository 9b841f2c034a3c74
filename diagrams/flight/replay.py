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
import functools
import math
from pathlib import Path

import numpy as np

from ckm_drake import flight_log
from ckm_drake.flight_log.reader import FlightLog, LogError, decode_image
from diagrams.stations.replay import Replay

NEEDED = (flight_log.SLIDER_STATUS, flight_log.SLIDER_COMMAND, "/camera0/frame")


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
    frames_meta = log.json("/camera0/frame")
    colour = dict(zip(log.log_times(flight_log.COLOUR), log.messages(flight_log.COLOUR), strict=True))
    depth = dict(zip(log.log_times(flight_log.DEPTH), log.messages(flight_log.DEPTH), strict=True))
    frames = []
    for meta in frames_meta:
        if meta.get("initial"):
            continue
        ns = int(round(meta["t"] * 1e9))
        if meta.get("colour") and ns not in colour:
            raise LogError(f"{log.path}: the frame at t = {meta['t']:.3f} s has no {flight_log.COLOUR} image")
        frames.append(
            (meta["t"], meta["image_time"], functools.partial(_load, colour.get(ns), depth.get(ns)))
        )
    initial = next((m["image_time"] for m in frames_meta if m.get("initial")), -math.inf)
    return Replay(
        status_times=[m["t"] for m in status],
        status_values=[m["positions_m"] for m in status],
        status_period=run["status_period"],
        status_unrestricted=run["clock"] == "simulated",
        frames=frames,
        frame_initial_time=initial,
        camera_period=run["camera_period"],
        depth=bool(depth),
    )


def _load(colour, depth):
    rgb = decode_image(colour) if colour is not None else None
    z = None
    if depth is not None:  # the millimetres back to metres as a D435i's z16 unit gives them (float32)
        z = decode_image(depth).astype(np.float32) * np.float32(1e-3)
    return rgb, z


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
