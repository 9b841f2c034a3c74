"""Opens a trial's flight log and wires its recorder to the station and the experiment's signals.

Every log holds the station's streams (slider status and command, the estimate, the camera, the link's
health on hardware, the truth in simulation under ``/truth``) and the experiment's own (its
``LogInput``s, under ``/task`` unless they name a topic), the resolved scenario and the robot as YAML
attachments, and a ``run`` record of what ran.
"""

import contextlib
import hashlib
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.math import RigidTransform

from ckm_drake import flight_log
from ckm_drake.flight_log.writer import FlightLogWriter
from systems.flight_recorder import CameraStream, FlightRecorder, Stream

ROOT = Path(__file__).resolve().parents[2]
RENDERED = "truth.camera0.rendered_rgb_image"
"""The simulated station's image before its noise."""


def code_version() -> str:
    """``git describe --always --dirty`` of the checkout, or the installed package's version."""
    try:
        out = subprocess.run(
            ["git", "-C", str(ROOT), "describe", "--always", "--dirty", "--tags"],
            capture_output=True, text=True, timeout=5, check=True,
        )  # fmt: skip
        return out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        from importlib.metadata import PackageNotFoundError, version

        try:
            return f"ckm-drake {version('ckm-drake')}"
        except PackageNotFoundError:
            return "unknown"


def file_sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def open_log(
    path: Path, experiment: str, scenario, run: dict, *, colour_format: str = "png"
) -> FlightLogWriter:
    """A trial's writer, its attachments and ``run`` record written; ``run`` adds what the replay needs
    (the case, the seed, the periods)."""
    station = getattr(scenario, "station", None)
    wall_clock = station is not None and station.on_hardware
    # on the wall clock a frame the encoder cannot take now is dropped: the set-points must not wait
    writer = FlightLogWriter(path, colour_format=colour_format, wait_for_images=not wall_clock)
    writer.attach("scenario.yaml", "application/yaml", yaml_dump_typed(scenario))
    writer.attach("robot.yaml", "application/yaml", yaml_dump_typed(scenario.robot))
    model = getattr(scenario, "model_path", None)
    writer.metadata(
        flight_log.RUN,
        {
            "experiment": experiment,
            "backend": station.backend if station is not None else "simulated",
            "clock": "wall" if wall_clock else "simulated",
            "version": code_version(),
            "command": shlex.join(sys.argv),
            "model_sha256": file_sha256(model) if model is not None and Path(model).is_file() else "",
            "colour_format": colour_format,
            **run,
        },
    )
    return writer


def status_period(scenario, replay=None) -> float:
    """How often the station's slider status changes: the plant's step, the hardware's control period or
    the replayed log's."""
    if replay is not None:
        return replay.status_period
    return 1.0 / scenario.control_rate if scenario.station.on_hardware else scenario.plant.time_step


@contextlib.contextmanager
def trial_log(path: Path, experiment: str, scenario, run: dict, colour_format, *, replay=None, camera=None):
    """One trial's writer (None without ``colour_format``), closed however the trial ends. ``run``: the
    case, seed and tag (and what else the experiment's replay needs); the periods are added from the
    ``scenario`` and its ``camera`` (default ``scenario.camera``)."""
    if not colour_format:
        yield None
        return
    camera = camera or scenario.camera
    run = {
        **run,
        "control_period": 1.0 / scenario.control_rate,
        "status_period": status_period(scenario, replay),
        "camera_period": 1.0 / camera.fps,
    }
    writer = open_log(path, experiment, scenario, run, colour_format=colour_format)
    try:
        yield writer
    finally:
        writer.close()


def _positions(key: str):
    return lambda v: {key: np.asarray(v).tolist()}


def station_streams(station, *, sample_period: float, status_period: float) -> list[tuple[Stream, object]]:
    """(stream, source port) for what every station has, and its ``hardware.*`` or ``truth.*``: the slider
    status at every change (what a replay plays), the rest every ``sample_period`` [s]."""
    out = [
        (
            Stream(
                "slider_status",
                flight_log.SLIDER_STATUS,
                status_period,
                size=9,
                to_json=_positions("positions_m"),
            ),
            station.GetOutputPort("robot.slider_status"),
        ),
        (
            Stream("X_WT", "/robot/X_WT", sample_period, model=RigidTransform(), frames=("W", "T_estimated")),
            station.GetOutputPort("robot.X_WT"),
        ),
        (
            Stream(
                "estimated_bending",
                "/robot/estimated_bending",
                sample_period,
                size=6,
                to_json=_positions("bending_per_m"),
            ),
            station.GetOutputPort("robot.estimated_bending"),
        ),
    ]
    optional = [
        ("hardware.link_ok", Stream("link_ok", "/hardware/link_ok", sample_period, size=1)),
        ("hardware.faults", Stream("faults", "/hardware/faults", sample_period, size=1)),
        (
            "truth.X_WT",
            Stream("truth_X_WT", "/truth/X_WT", sample_period, model=RigidTransform(), frames=("W", "T")),
        ),
        (
            "truth.bending",
            Stream(
                "truth_bending", "/truth/bending", sample_period, size=6, to_json=_positions("bending_per_m")
            ),
        ),
    ]
    out += [(stream, station.GetOutputPort(port)) for port, stream in optional if station.HasOutputPort(port)]
    return out


def task_streams(log_inputs, sources: dict, period: float, offset: float) -> list[tuple[Stream, object]]:
    """The experiment's ``runner.LogInput``s (each with its source port in ``sources``) as JSON streams,
    their columns as fields."""
    out = []
    for item in log_inputs:
        columns, convert = item.columns, item.convert

        def to_json(value, columns=columns, convert=convert):
            return dict(zip(columns, convert(value) if convert else np.asarray(value).tolist(), strict=True))

        topic = item.topic or f"/task/{item.name}"
        size = None if item.model is not None else (item.size or len(item.columns))
        stream = Stream(item.name, topic, period, offset, size=size, model=item.model, to_json=to_json)
        out.append((stream, sources[item.name]))
    return out


def add_recorder(
    builder,
    station,
    writer: FlightLogWriter,
    *,
    command,
    control_period: float,
    status_period: float,
    sample_period: float | None = None,
    camera=None,
    streams=(),
    annotations=(),
) -> FlightRecorder:
    """Adds "log.flight_recorder" with the station's streams (sampled every ``sample_period`` [s], default
    ``control_period``), ``command`` (the slider set-points' source
    port), the camera (a ``SimCameraConfig`` whose frames the station's ``camera0.*`` outputs give), the
    experiment's ``streams`` ((stream, port), see :func:`task_streams`) and ``annotations`` ((stream,
    {input: port}))."""
    wired = station_streams(
        station, sample_period=sample_period or control_period, status_period=status_period
    )
    command_stream = Stream(
        "slider_command",
        flight_log.SLIDER_COMMAND,
        control_period,
        size=9,
        to_json=_positions("setpoints_m"),
    )
    wired += [(command_stream, command), *streams]
    camera_stream = None
    if camera is not None:
        intr = camera.intrinsics()
        K = np.array([[intr.fx, 0, intr.cx], [0, intr.fy, intr.cy], [0, 0, 1]])
        has_depth = station.HasOutputPort("camera0.depth_image")
        rendered = camera.noise_std > 0 and station.HasOutputPort(RENDERED)
        camera_stream = CameraStream(
            1.0 / camera.fps, K, camera.width, camera.height, depth=has_depth, rendered=rendered
        )
        if rendered:  # the noise is the seed's and the image time's: the image before it is logged
            writer.metadata(
                flight_log.CAMERA,
                {"colour": "rendered", "noise_std": camera.noise_std, "noise_seed": camera.seed},
            )
    recorder = builder.AddNamedSystem(
        "log.flight_recorder",
        FlightRecorder(writer, [s for s, _ in wired], camera_stream, [a for a, _ in annotations]),
    )
    for stream, port in wired:
        builder.Connect(port, recorder.GetInputPort(stream.name))
    if camera_stream is not None:
        for name in ("rgb_image", "image_time") + (("depth_image",) if camera_stream.depth else ()):
            builder.Connect(station.GetOutputPort(f"camera0.{name}"), recorder.GetInputPort(name))
        if camera_stream.rendered:
            builder.Connect(station.GetOutputPort(RENDERED), recorder.GetInputPort("rendered_rgb_image"))
    for _, ports in annotations:
        for name, port in ports.items():
            builder.Connect(port, recorder.GetInputPort(name))
    return recorder
