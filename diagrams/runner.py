"""What every experiment shares: the actuation chain, the frame logger and its CSV, the run loop on either
station, the Meshcat recording, the progress line, parallel runs and the results file.

An experiment adds only its front end (detector -> servo), its reference or task sequencer, its scene and
its metrics; see ``diagrams/experiments/heart/``.
"""

import contextlib
import csv
import ctypes
import dataclasses
import json
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from ckm_drake.params import RobotParams
from diagrams.signals import raise_if_stopped, stop_in
from systems.cable_mapper import CableMapper
from systems.velocity_kinematics import VelocityKinematics

# --- the actuation chain ----------------------------------------------------------------------------------


def add_cable_mapper(builder: DiagramBuilder, station, robot: RobotParams, *, period: float, max_rate: float):
    """Cable mapper -> the station's sliders; returns the mapper (its ``arc_parameters`` input is free)."""
    mapper = builder.AddNamedSystem(
        "control.cable_mapper", CableMapper(robot, period=period, max_rate=max_rate)
    )
    builder.Connect(mapper.GetOutputPort("slider_setpoints"), station.GetInputPort("robot.slider_command"))
    return mapper


def add_actuation(
    builder: DiagramBuilder, station, robot: RobotParams, *, period: float, max_rate: float, **vk_kwargs
) -> VelocityKinematics:
    """Velocity kinematics -> cable mapper -> the station's sliders; returns the velocity kinematics, whose
    ``task_velocity`` input the experiment's servo drives (``vk_kwargs`` go to VelocityKinematics)."""
    vk = builder.AddNamedSystem(
        "control.velocity_kinematics", VelocityKinematics(robot, period=period, **vk_kwargs)
    )
    mapper = add_cable_mapper(builder, station, robot, period=period, max_rate=max_rate)
    builder.Connect(vk.GetOutputPort("arc_parameters"), mapper.GetInputPort("arc_parameters"))
    return vk


# --- the frame logger -------------------------------------------------------------------------------------


@dataclasses.dataclass
class LogInput:
    """One input of the frame logger: a vector port of ``size`` (default ``len(columns)``), or with a
    ``model`` an abstract one; ``convert`` turns its value into ``len(columns)`` numbers."""

    name: str
    columns: list[str]
    model: object = None
    """For an abstract input: a model value (e.g. ``RigidTransform()``)."""
    convert: Callable | None = None
    size: int | None = None
    topic: str = ""
    """Its topic in a flight log (default ``/task/NAME``)."""


def pose_position(X: RigidTransform) -> list[float]:
    return list(X.translation())


ESTIMATE_INPUTS = [
    LogInput("X_WT_estimated", ["est_x", "est_y", "est_z"], RigidTransform(), pose_position),
    LogInput("X_WT_true", ["tip_x", "tip_y", "tip_z"], RigidTransform(), pose_position),
]
"""The tip as the robot estimates it (``robot.X_WT``) and as it is (``truth.X_WT``; NaN on hardware)."""


class FrameLogger(LeafSystem):
    """Hands one row per period to ``sink``: the time, then every input's columns.

    .. pydrake_system::

        name: FrameLogger
        input_ports:
        - (one per LogInput)

    A publish event, so it never changes the simulation.
    """

    def __init__(self, inputs: list[LogInput], period: float, offset: float, sink: Callable):
        super().__init__()
        self._sink = sink
        self._ports = []
        for item in inputs:
            if item.model is None:
                port = self.DeclareVectorInputPort(item.name, item.size or len(item.columns))
            else:
                port = self.DeclareAbstractInputPort(item.name, AbstractValue.Make(item.model))
            self._ports.append((port, item.convert))
        self.DeclarePeriodicPublishEvent(period, offset, self._publish)

    def _publish(self, context) -> None:
        row = [context.get_time()]
        for port, convert in self._ports:
            value = port.Eval(context)
            row += list(convert(value)) if convert else list(value)
        self._sink(row)


def log_columns(inputs: list[LogInput]) -> list[str]:
    return ["t_s"] + [c for item in inputs for c in item.columns]


def connect_estimate_logging(builder: DiagramBuilder, station, logger) -> None:
    """Wires :data:`ESTIMATE_INPUTS`: the truth where the station has it, NaN where it does not."""
    builder.Connect(station.GetOutputPort("robot.X_WT"), logger.GetInputPort("X_WT_estimated"))
    if station.HasOutputPort("truth.X_WT"):
        builder.Connect(station.GetOutputPort("truth.X_WT"), logger.GetInputPort("X_WT_true"))
    else:  # the hardware has no ground truth
        unknown = builder.AddNamedSystem("log.no_truth", _ConstantPose(np.full(3, np.nan)))
        builder.Connect(unknown.get_output_port(), logger.GetInputPort("X_WT_true"))


def nan_source(builder: DiagramBuilder, name: str, size: int):
    """A constant NaN vector: a logged quantity the station cannot measure."""
    return builder.AddNamedSystem(name, ConstantVectorSource(np.full(size, np.nan))).get_output_port()


class _ConstantPose(LeafSystem):
    """A pose output whose translation is ``p`` (NaN for 'unknown')."""

    def __init__(self, p):
        super().__init__()
        X = RigidTransform()
        X.set_translation(np.asarray(p, float))
        self.DeclareAbstractOutputPort("X", lambda: AbstractValue.Make(X), lambda c, o: o.set_value(X))


@contextlib.contextmanager
def csv_log(path: Path, columns: list[str]) -> Iterator[tuple[Callable, list]]:
    """Yields (sink, rows): each row goes to ``path`` at once (flushed, so a failed or interrupted run
    keeps what it did) and into ``rows`` for the metrics."""
    rows: list = []
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(columns)
        f.flush()

        def sink(row) -> None:
            rows.append(row)
            writer.writerow(row)
            f.flush()

        yield sink, rows


def estimate_error(data: np.ndarray, columns: list[str], start: float = 0.0, phases=None) -> dict:
    """The slider-based tip estimate against the truth, Euclidean error [mm], RMS and max, over the rows
    logged from ``start`` [s] (after a settle: a static estimate does not follow the start's swing); with
    ``phases`` (the IntEnum of a ``phase`` column), also ``by_phase``. None on hardware (no truth)."""
    est = data[:, [columns.index(c) for c in ("est_x", "est_y", "est_z")]]
    true = data[:, [columns.index(c) for c in ("tip_x", "tip_y", "tip_z")]]
    e = np.linalg.norm(est - true, axis=1) * 1000
    keep = np.isfinite(e) & (data[:, columns.index("t_s")] >= start)
    out = _rms_max(e[keep])
    if phases is not None:
        phase = data[:, columns.index("phase")]
        out["by_phase"] = {
            p.name.lower(): _rms_max(e[keep & (phase == p)]) for p in phases if (keep & (phase == p)).any()
        }
    return out


def _rms_max(e: np.ndarray) -> dict:
    if not len(e):
        return {"tip_rms_mm": None, "tip_max_mm": None}
    return {"tip_rms_mm": float(np.sqrt(np.mean(e**2))), "tip_max_mm": float(e.max())}


def estimate_summary(results: list[dict]) -> dict:
    """The estimate's error over a case's trials or runs [mm]: the RMS of their RMS errors, the largest
    error."""
    rms = [
        r["estimate_error"]["tip_rms_mm"] for r in results if r["estimate_error"]["tip_rms_mm"] is not None
    ]
    peak = [
        r["estimate_error"]["tip_max_mm"] for r in results if r["estimate_error"]["tip_max_mm"] is not None
    ]
    return {
        "estimate_error_rms_mm": float(np.sqrt(np.mean(np.square(rms)))) if rms else None,
        "estimate_error_max_mm": float(max(peak)) if peak else None,
    }


# --- the run loop ---------------------------------------------------------------------------------------


class LinkLostError(RuntimeError):
    """The Teensy link dropped, or the device latched a fault, during a run on the robot."""


class CameraLostError(RuntimeError):
    """The camera's stream stopped during a run on the robot."""


def make_simulator(diagram, on_hardware: bool) -> Simulator:
    simulator = Simulator(diagram)
    if on_hardware:
        simulator.set_target_realtime_rate(1.0)  # the diagram's clock is the wall clock
    return simulator


def advance(
    simulator: Simulator, diagram, end: float, *, tag: str = "", progress=None, chunk=None, after_chunk=None
) -> None:
    """Runs to ``end`` [s]; with a station that exports ``hardware.link_ok``, in short steps that stop the
    run (:class:`LinkLostError`) when the link or a fault drops, and (:class:`CameraLostError`) when
    ``hardware.camera_ok`` does. ``after_chunk(context)``, if given, runs
    after every ``chunk`` [s] (what must change between steps, such as a constraint's activity) and ends the
    run early by returning True."""
    ctx = simulator.get_mutable_context()
    watch_link = diagram.HasOutputPort("hardware.link_ok")
    watch_camera = diagram.HasOutputPort("hardware.camera_ok")
    chunk = chunk or (0.1 if watch_link else 0.5)
    while ctx.get_time() < end - 1e-9:
        try:
            simulator.AdvanceTo(min(end, ctx.get_time() + chunk))
        except Exception as e:  # a signal that landed inside a C extension: the stop it was
            if (stopped := stop_in(e)) is not None:
                raise stopped from None
            raise
        raise_if_stopped()  # one whose exception an extension dropped without a trace
        if after_chunk is not None and after_chunk(ctx):
            return
        if progress:
            progress(f"{tag}: {ctx.get_time():5.1f} / {end:.1f} s")
        if watch_link and ctx.get_time() > 0.5:
            if diagram.GetOutputPort("hardware.link_ok").Eval(ctx)[0] < 0.5:
                raise LinkLostError("the Teensy link is lost or a fault is latched: run stopped")
            if watch_camera and diagram.GetOutputPort("hardware.camera_ok").Eval(ctx)[0] < 0.5:
                raise CameraLostError(
                    "the camera's stream stopped (no new frame for half a second: its cable, its USB port?): "
                    "run stopped"
                )


def new_meshcat(record: bool, frame: tuple | None = None, port: int | None = None) -> Meshcat | None:
    """A localhost Meshcat for a recording (or None), its camera framed on ``frame`` = (lowest, highest)
    corner of what must be seen [m], the robot's base at the origin."""
    if not record:
        return None
    meshcat = Meshcat(MeshcatParams(host="localhost", port=port))
    frame_view(meshcat, *(frame or ([-0.15, -0.15, 0.0], [0.15, 0.15, 0.72])))
    return meshcat


def frame_view(meshcat: Meshcat, lowest, highest) -> None:
    """Points the camera at the middle of the box (lowest, highest) from the front-right and a little above,
    close enough that the box fills most of the default 75-degree view (Meshcat's own default camera is
    metres away, where the 0.7 m robot is a few pixels high)."""
    lowest, highest = np.asarray(lowest, float), np.asarray(highest, float)
    target = (lowest + highest) / 2
    size = float(np.max(highest - lowest))
    direction = np.array([0.55, -0.75, 0.35]) / np.linalg.norm([0.55, -0.75, 0.35])
    meshcat.SetCameraPose(target + 1.05 * size * direction, target)


@contextlib.contextmanager
def meshcat_recording(meshcat: Meshcat | None, path: Path):
    """Records the block and writes a self-contained HTML file to ``path``, also when it fails."""
    if meshcat is None:
        yield
        return
    meshcat.StartRecording()
    try:
        yield
    finally:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        path.write_text(meshcat.StaticHtml())


# --- progress, results, parallel runs --------------------------------------------------------------------


class Progress:
    """A one-line progress display on stderr."""

    def __init__(self):
        self._start = time.monotonic()

    def __call__(self, text: str) -> None:
        print(f"\r[{time.monotonic() - self._start:6.0f} s] {text:60s}", end="", file=sys.stderr, flush=True)

    def done(self) -> None:
        print(file=sys.stderr)


def write_json(path: Path, payload: dict) -> None:
    """Writes ``payload`` to ``path`` whole or not at all (a temporary file renamed over it)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(payload, indent=1))
    os.replace(tmp, path)


def _worker_init() -> None:
    """A worker ends with its parent (Linux) and leaves Ctrl-C to it: the parent stops the pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def run_parallel(func: Callable, work: Iterable, jobs: int) -> Iterator:
    """``func(w)`` for every ``w``, in ``jobs`` processes (in this one if 1), yielded as each finishes.

    Closing the generator (a finished loop, an error in a worker, Ctrl-C, SIGTERM or SIGHUP in the parent)
    terminates the workers at once: no new run starts and no process is left behind."""
    work = list(work)
    if jobs == 1 or len(work) <= 1:
        for w in work:
            yield func(w)
        return
    pool = multiprocessing.get_context("spawn").Pool(min(jobs, len(work)), initializer=_worker_init)
    try:
        yield from pool.imap_unordered(func, work)
    finally:
        pool.terminate()
        pool.join()
