"""Eye-to-hand heart tracking (paper section 3.3, Table 4), simulated end to end.

Scene: the robot stands vertically; a laser on its tip points up (+z) at a horizontal screen; a fixed
camera 0.23 m above the screen looks down at it and sees the laser dot, which is drawn where the beam
meets the screen. Loop, as on the real robot: rendered image -> laser-dot detector -> eye-to-hand servo
(pixel error -> tip velocity through the calibrated map of eq. 31) -> velocity kinematics (x, y and the
tangent angles held, so the laser keeps pointing up) -> cable mapper -> sliders -> tendon plant with
gravity. The map is calibrated first by a calibration run. The loop closes only through the camera.
"""

import contextlib
import csv
import dataclasses
import gc
import json
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.common.yaml import yaml_load_typed
from pydrake.geometry import (
    Meshcat,
    MeshcatParams,
)
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from ckm_drake.heart import PAPER_TABLE4, POINT_COUNTS, centred_heart, tracking_metrics
from ckm_drake.kinematics import Coordinates, bending_to_arc_config, forward_kinematics
from ckm_drake.params import RobotParams
from ckm_drake.plant import PlantParams, tool_offset
from ckm_drake.resolved_rates import ResolvedRateConfig, Task, inverse_kinematics
from ckm_drake.servo import FeatureMeasurement, Gain, ImageToRobotMap, fit_image_to_robot_map
from diagrams.hardware_station import make_hardware_station
from diagrams.sim_station import make_sim_station
from systems.cable_mapper import CableMapper
from systems.eye_to_hand_servo import EyeToHandServo
from systems.heart_reference import HeartReference
from systems.laser_dot_detector import LaserDotDetector
from systems.sim_camera import SimCameraConfig
from systems.velocity_kinematics import VelocityKinematics

SCENARIOS = Path(__file__).parent / "scenarios"


def _default_camera() -> SimCameraConfig:
    return SimCameraConfig(noise_std=3.0, parent_frame="world", rpy_deg=[180.0, 0.0, 0.0])


@dataclasses.dataclass
class HeartScenario:
    """Every setting of a heart-tracking experiment (load from YAML with :func:`load_scenario`)."""

    robot: RobotParams = dataclasses.field(default_factory=RobotParams)
    plant: PlantParams = dataclasses.field(default_factory=PlantParams)
    camera: SimCameraConfig = dataclasses.field(default_factory=_default_camera)
    laser_to_screen: float = 0.15
    """Distance from the laser (straight robot) up to the screen [m]."""
    camera_to_screen: float = 0.23
    """Distance from the camera down to the screen [m] (paper: 0.23 m)."""
    heart_duration: float = 12.0
    """Time for the whole heart, the same for every point count [s]."""
    approach_time: float = 2.0
    """Time at the first point before the heart starts; not counted in the metrics [s]."""
    first_points: int = 0
    """Track only the first N points (0: all); for short test runs."""
    gain: float = 4.0
    """Servo gain lambda [1/s]."""
    controller: str = "planar_map"
    """'planar_map': the paper's eq. 31 map to a tip velocity, laser direction held; 'laser_ray': the exact
    kinematics of the dot (where the tip's beam meets the screen) as the task, the redundancy pulled
    towards the straight pose."""
    posture_gain: float = 1.0
    """Null-space pull towards the straight pose with the 'laser_ray' controller [1/s]."""
    reference: str = "path"
    """'path': follow the polyline through the points with feed-forward; 'points': step to each point."""
    servo_rate: float = 30.0
    control_rate: float = 100.0
    """Rate of the velocity kinematics and the cable mapper [Hz]."""
    slider_max_rate: float = 0.05
    """Slider speed limit [m/s]."""
    calibration_offsets: list[float] = dataclasses.field(default_factory=lambda: [-0.012, 0.0, 0.012])
    """Tip offsets along x and y of the calibration grid [m]."""
    calibration_settle: float = 1.0
    """Settling time at each calibration pose [s]."""
    meshcat_publish_period: float = 1 / 15


def load_scenario(path: str | Path | None = None, text: str | None = None) -> HeartScenario:
    """The default scenario, updated from a YAML file and then from YAML text (either may be None)."""
    scenario = HeartScenario()
    if path:
        scenario = yaml_load_typed(schema=HeartScenario, filename=str(path), defaults=scenario)
    if text:
        scenario = yaml_load_typed(schema=HeartScenario, data=text, defaults=scenario)
    return scenario


class _FrameLogger(LeafSystem):
    """Records one row per camera frame (a publish event, so it never changes the simulation)."""

    def __init__(self, period: float, offset: float, intrinsics, camera_pose: RigidTransform, sink):
        super().__init__()
        self._sink = sink
        self._intrinsics = intrinsics
        self._X_CW = camera_pose.inverse()
        self._features = self.DeclareAbstractInputPort("features", AbstractValue.Make(FeatureMeasurement()))
        self._target = self.DeclareVectorInputPort("target", 2)
        self._index = self.DeclareVectorInputPort("target_index", 1)
        self._truth = self.DeclareVectorInputPort("p_WS", 3)
        self._saturated = self.DeclareVectorInputPort("saturated", 1)
        self.DeclarePeriodicPublishEvent(period, offset, self._publish)

    def _publish(self, context) -> None:
        m = self._features.Eval(context)
        p = self._truth.Eval(context)
        true_px = (
            self._intrinsics.project((self._X_CW @ p).reshape(1, 3))[0]
            if np.all(np.isfinite(p))
            else [np.nan] * 2
        )
        detected = m.pixels[0] if m.valid else [np.nan, np.nan]
        self._sink(
            [
                context.get_time(),
                int(self._index.Eval(context)[0]),
                *self._target.Eval(context),
                *detected,
                *true_px,
                float(m.valid),
                float(self._saturated.Eval(context)[0]),
            ]
        )


LOG_COLUMNS = [
    "t_s",
    "target_index",
    "target_x",
    "target_y",
    "dot_x",
    "dot_y",
    "true_x",
    "true_y",
    "valid",
    "saturated",
]


def _laser_offset(scenario: HeartScenario) -> np.ndarray:
    """X_TE of the plant's "laser" frame."""
    return tool_offset(scenario.plant)


def _straight_laser(scenario: HeartScenario) -> np.ndarray:
    """p_WE: where the laser sits on the straight robot [m]."""
    X_WE = forward_kinematics(scenario.robot, np.zeros(6), Coordinates.BENDING) @ _laser_offset(scenario)
    return X_WE[:3, 3]


def _screen_height(scenario: HeartScenario) -> float:
    """Height of the screen: laser_to_screen above the straight robot's laser [m]."""
    return float(_straight_laser(scenario)[2]) + scenario.laser_to_screen


@dataclasses.dataclass
class _Rig:
    diagram: object
    simulator: Simulator
    camera: SimCameraConfig


@dataclasses.dataclass
class Hardware:
    """The real robot (or the emulator): its link and camera driver, opened by the caller."""

    link: object
    camera: object

    @contextlib.contextmanager
    def armed(self):
        """Enabled for one diagram's run, disabled (sliders stopped) after it, also on an error: between
        runs nothing streams set-points, and a disabled robot does not trip the watchdog meanwhile."""
        from hardware_interface.protocol import Command

        self.link.command(Command.ENABLE)
        try:
            yield
        finally:
            self.link.command(Command.DISABLE)


def _station(scenario: HeartScenario, seed: int, meshcat: Meshcat | None, hardware: Hardware | None):
    """The simulated station with screen, laser spot and camera, or the hardware station."""
    if hardware is not None:
        diagram, _ = make_hardware_station(
            scenario.robot,
            hardware.link,
            hardware.camera,
            period=1.0 / scenario.control_rate,
            travel=scenario.plant.slider_travel,
            camera_period=1.0 / scenario.camera.fps,
        )
        return diagram, scenario.camera
    screen_height = _screen_height(scenario)
    cam = dataclasses.replace(
        scenario.camera, seed=seed, xyz=[0.0, 0.0, screen_height + scenario.camera_to_screen]
    )
    diagram, _ = make_sim_station(
        scenario.robot,
        scenario.plant,
        meshcat=meshcat,
        camera=cam,
        screen_height=screen_height,
        meshcat_publish_period=scenario.meshcat_publish_period,
    )
    return diagram, cam


def _controller(builder: DiagramBuilder, scenario: HeartScenario, image_map: ImageToRobotMap, dt: float):
    """The eye-to-hand servo and the velocity kinematics of the chosen controller."""
    laser = _laser_offset(scenario)
    if scenario.controller == "planar_map":
        config, size, gain = ResolvedRateConfig(task=Task.PAPER, rows=[0, 1, 3, 4]), 4, 0.0
    elif scenario.controller == "laser_ray":
        height = _screen_height(scenario)
        config, size, gain = (
            ResolvedRateConfig(task=Task.LASER_DOT, plane_height=height),
            2,
            scenario.posture_gain,
        )
    else:
        raise ValueError(f"controller = {scenario.controller!r}; allowed: 'planar_map', 'laser_ray'")
    servo = builder.AddNamedSystem(
        "control.eye_to_hand",
        EyeToHandServo(
            image_map,
            Gain(scenario.gain, scenario.gain),
            period=1.0 / scenario.servo_rate,
            task_size=size,
            offset=2e-4,
        ),
    )
    vk = builder.AddNamedSystem(
        "control.velocity_kinematics",
        VelocityKinematics(
            scenario.robot,
            np.zeros(6),
            task=config.task,
            period=dt,
            X_TE=laser,
            config=config,
            posture_gain=gain,
            q_rest=np.zeros(6),
        ),
    )
    return servo, vk


def _build(
    scenario: HeartScenario,
    *,
    seed: int,
    image_map: ImageToRobotMap | None,
    points,
    sink,
    meshcat: Meshcat | None = None,
    hardware: Hardware | None = None,
) -> _Rig:
    """Station + controller: with ``image_map`` the closed loop, without it the calibration rig, whose
    ``arc_command`` input takes the arc parameters to hold."""
    builder = DiagramBuilder()
    station_diagram, cam = _station(scenario, seed, meshcat, hardware)
    station = builder.AddNamedSystem("station", station_diagram)
    frame = 1.0 / cam.fps
    detector = builder.AddNamedSystem("camera0.laser_detector", LaserDotDetector(frame, offset=1e-4))
    builder.Connect(station.GetOutputPort("camera0.rgb_image"), detector.GetInputPort("rgb_image"))
    builder.Connect(station.GetOutputPort("camera0.image_time"), detector.GetInputPort("image_time"))
    dt = 1.0 / scenario.control_rate
    mapper = builder.AddNamedSystem(
        "control.cable_mapper",
        CableMapper(
            scenario.robot, period=dt, travel=scenario.plant.slider_travel, max_rate=scenario.slider_max_rate
        ),
    )
    builder.Connect(mapper.GetOutputPort("slider_setpoints"), station.GetInputPort("robot.slider_command"))
    reference = builder.AddNamedSystem(
        "reference.heart",
        HeartReference(points, scenario.approach_time, scenario.heart_duration, scenario.reference),
    )
    zero = builder.AddNamedSystem("control.zero", ConstantVectorSource([0.0]))
    saturated = zero.get_output_port()
    if image_map is None:
        builder.ExportInput(mapper.GetInputPort("arc_parameters"), "arc_command")
    else:
        servo, vk = _controller(builder, scenario, image_map, dt)
        builder.Connect(detector.GetOutputPort("features"), servo.GetInputPort("features"))
        builder.Connect(reference.GetOutputPort("desired_feature"), servo.GetInputPort("desired_feature"))
        builder.Connect(
            reference.GetOutputPort("desired_feature_rate"), servo.GetInputPort("desired_feature_rate")
        )
        builder.Connect(servo.GetOutputPort("V_WE"), vk.GetInputPort("V_WE"))
        builder.Connect(vk.GetOutputPort("arc_parameters"), mapper.GetInputPort("arc_parameters"))
        saturated = vk.GetOutputPort("saturated")
    if sink is not None:
        logger = builder.AddNamedSystem(
            "log.frames", _FrameLogger(frame, 3e-4, cam.intrinsics(), cam.X_PC(), sink)
        )
        builder.Connect(detector.GetOutputPort("features"), logger.GetInputPort("features"))
        builder.Connect(reference.GetOutputPort("target"), logger.GetInputPort("target"))
        builder.Connect(reference.GetOutputPort("target_index"), logger.GetInputPort("target_index"))
        builder.Connect(saturated, logger.GetInputPort("saturated"))
        if station.HasOutputPort("truth.p_WS"):
            builder.Connect(station.GetOutputPort("truth.p_WS"), logger.GetInputPort("p_WS"))
        else:  # the hardware has no ground truth
            unknown = builder.AddNamedSystem("log.no_truth", ConstantVectorSource(np.full(3, np.nan)))
            builder.Connect(unknown.get_output_port(), logger.GetInputPort("p_WS"))
    builder.ExportOutput(detector.GetOutputPort("features"), "features")
    if hardware is not None:
        builder.ExportOutput(station.GetOutputPort("hardware.link_ok"), "hardware.link_ok")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    if hardware is not None:
        simulator.set_target_realtime_rate(1.0)
    return _Rig(diagram, simulator, cam)


def calibrate(scenario: HeartScenario, progress=None, hardware: Hardware | None = None) -> ImageToRobotMap:
    """Moves the tip over a grid, records where the camera sees the dot, fits eq. 31 by least squares.

    The robot coordinates of each pose are what the controller believes: the forward kinematics of the
    commanded arc parameters (the real robot has nothing else); gravity sag and the cables' compliance
    are in the images, so the fit absorbs their linear part and its residual reports the rest.
    """
    rig = _build(scenario, seed=12345, image_map=None, points=np.zeros((1, 2)), sink=None, hardware=hardware)
    ctx = rig.simulator.get_mutable_context()
    port = rig.diagram.GetInputPort("arc_command")
    laser = _laser_offset(scenario)
    p0 = _straight_laser(scenario)
    grid = [(dx, dy) for dx in scenario.calibration_offsets for dy in scenario.calibration_offsets]
    arcs, u = [], np.zeros(6)
    for dx, dy in grid:  # all poses first: on the robot the diagram must not pause between them
        u = inverse_kinematics(
            scenario.robot, p0 + [dx, dy, 0.0], tool_axis_target=[0, 0, 1], q0=u, X_TE=laser, tolerance=1e-3
        )
        arcs.append(bending_to_arc_config(scenario.robot, u))
    pixels, robot_xy = [], []
    with hardware.armed() if hardware else contextlib.nullcontext():
        for k, arc in enumerate(arcs):
            port.FixValue(ctx, arc)
            rig.simulator.AdvanceTo(ctx.get_time() + scenario.calibration_settle)
            m = rig.diagram.GetOutputPort("features").Eval(ctx)
            if m.valid:
                pixels.append(m.pixels[0])
                robot_xy.append((forward_kinematics(scenario.robot, arc) @ laser)[:2, 3])
            if progress:
                progress(f"calibration {k + 1}/{len(grid)}")
    return fit_image_to_robot_map(pixels, robot_xy)


def run_once(
    scenario: HeartScenario,
    num_points: int,
    image_map: ImageToRobotMap,
    *,
    seed: int,
    out_dir: Path,
    tag: str,
    record: bool = False,
    progress=None,
    hardware: Hardware | None = None,
) -> dict:
    """One heart run; writes ``{tag}.csv`` row by row (kept if the run fails) and returns its metrics."""
    intr = scenario.camera.intrinsics()
    points = centred_heart(num_points, (intr.cx, intr.cy))
    if scenario.first_points:
        points = points[: scenario.first_points]
    duration = scenario.heart_duration * len(points) / num_points
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = out_dir / f"{tag}.csv"
    rows = []
    with open(csv_path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(LOG_COLUMNS)

        def sink(row):
            rows.append(row)
            writer.writerow(row)

        meshcat = Meshcat(MeshcatParams(host="localhost")) if record else None
        rig = _build(
            scenario,
            seed=seed,
            image_map=image_map,
            points=points,
            sink=sink,
            meshcat=meshcat,
            hardware=hardware,
        )
        end = scenario.approach_time + duration
        wall = time.perf_counter()
        if meshcat is not None:
            meshcat.StartRecording()
        try:
            with hardware.armed() if hardware else contextlib.nullcontext():
                _advance(rig, end, tag, progress, watch_link=hardware is not None)
        finally:
            wall = time.perf_counter() - wall
            if meshcat is not None:
                meshcat.StopRecording()
                meshcat.PublishRecording()
                (out_dir / f"{tag}.html").write_text(meshcat.StaticHtml())
    data = np.array(rows, float)
    tracking = data[(data[:, 1] >= 0) & (data[:, 1] < len(points)) & (data[:, 8] > 0)]
    errors = tracking[:, 4:6] - tracking[:, 2:4]
    true_errors = tracking[:, 6:8] - tracking[:, 2:4]
    frames = data[(data[:, 1] >= 0) & (data[:, 1] < len(points))]
    metrics = tracking_metrics(errors)
    metrics.update(
        {
            "seed": seed,
            "points": int(len(points)),
            "missed_frames": int(len(frames) - len(tracking)),
            "true_rmse": float(np.sqrt(np.nanmean(np.sum(true_errors**2, 1)))),
            "detection_rmse": float(
                np.sqrt(np.nanmean(np.sum((tracking[:, 4:6] - tracking[:, 6:8]) ** 2, 1)))
            ),
            "saturated_frames": int(tracking[:, 9].sum()),
            "wall_s": wall,
            "real_time_factor": end / wall,
            "csv": str(csv_path),
        }
    )
    del rig
    gc.collect()
    return metrics, data


def _advance(rig: _Rig, end: float, tag: str, progress, watch_link: bool) -> None:
    """Runs the diagram to ``end``; on the robot, in short steps that stop the run if the link fails."""
    sim, ctx = rig.simulator, rig.simulator.get_mutable_context()
    chunk = 0.1 if watch_link else 0.5
    while ctx.get_time() < end - 1e-9:
        sim.AdvanceTo(min(end, ctx.get_time() + chunk))
        if progress:
            progress(f"{tag}: {ctx.get_time():5.1f} / {end:.1f} s")
        if (
            watch_link
            and ctx.get_time() > 0.5
            and rig.diagram.GetOutputPort("hardware.link_ok").Eval(ctx)[0] < 0.5
        ):
            raise RuntimeError("the Teensy link is lost or a fault is latched: run stopped")


def _plot(path: Path, data, num_points: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 5))
    track = data[data[:, 1] >= 0]
    ax.plot(track[:, 2], track[:, 3], "k.", ms=4, label="target points")
    ax.plot(track[:, 4], track[:, 5], "r-", lw=1, label="laser dot (detected)")
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.set_title(f"heart tracking, {num_points} points")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _average(runs: list[dict]) -> dict:
    keys = ["max_x", "max_y", "min_x", "min_y", "mean_x", "mean_y", "rmse", "true_rmse"]
    return {k: float(np.mean([r[k] for r in runs])) for k in keys}


def format_table(results: dict) -> str:
    lines = [
        "Heart tracking (Table 4), pixels; ours averaged over the runs, paper's beside",
        f"{'points':>6} | {'max x':>6} {'max y':>6} | {'min x':>5} {'min y':>5} | "
        f"{'mean x':>6} {'mean y':>6} | {'RMSE':>5} {'paper':>6} | {'true':>5}",
    ]
    for n, res in results.items():
        a, p = res["average"], PAPER_TABLE4[int(n)]
        lines.append(
            f"{n:>6} | {a['max_x']:6.2f} {a['max_y']:6.2f} | {a['min_x']:5.2f} {a['min_y']:5.2f} | "
            f"{a['mean_x']:6.2f} {a['mean_y']:6.2f} | {a['rmse']:5.2f} {p['rmse']:6.2f} | "
            f"{a['true_rmse']:5.2f}"
        )
        lines.append(
            f"{'paper':>6} | {p['max_x']:6.2f} {p['max_y']:6.2f} | {p['min_x']:5.2f} {p['min_y']:5.2f} | "
            f"{p['mean_x']:6.2f} {p['mean_y']:6.2f} |"
        )
    lines.append("'true': RMSE of the rendered dot's true position (no detection noise) against the target.")
    return "\n".join(lines)


def _run_job(args):
    scenario, n, image_map, seed, out, tag, record = args
    metrics, data = run_once(scenario, n, image_map, seed=seed, out_dir=out, tag=tag, record=record)
    if record:
        _plot(out / f"heart_{n}.png", data, n)
    return n, metrics


def run_heart(
    scenario: HeartScenario,
    point_counts,
    runs: int,
    seed: int,
    out_dir: str | Path,
    json_path: str | Path | None = None,
    record: bool = True,
    jobs: int = 2,
    quiet: bool = False,
    hardware: Hardware | None = None,
):
    """Calibrates, runs every point count ``runs`` times (``jobs`` processes), writes files.

    Returns (payload, table text). Every run writes its CSV as it goes; the JSON is written at the end,
    also when a run fails or the command is interrupted (with the runs finished so far).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for n in point_counts:
        if n not in POINT_COUNTS:
            raise ValueError(f"--points {n}; allowed: {sorted(POINT_COUNTS)} (Table 4)")
    if runs < 1:
        raise ValueError(f"--runs {runs}; allowed: >= 1")
    if jobs < 1:
        raise ValueError(f"--jobs {jobs}; allowed: >= 1")
    progress = None if quiet else _Progress()
    payload = {"experiment": "heart_tracking", "scenario": _scenario_summary(scenario), "results": {}}
    json_file = Path(json_path) if json_path else out / "heart.json"
    finished: dict[int, list] = {n: [] for n in point_counts}
    try:
        if hardware is not None:
            jobs, record = 1, False  # one robot: the runs take turns
        image_map = calibrate(scenario, progress, hardware)
        payload["calibration"] = {
            "R": image_map.R.tolist(),
            "T": image_map.T.tolist(),
            "residual_rms_m": image_map.residual_rms,
        }
        work = [
            (scenario, n, image_map, seed + k, out, f"heart_{n}_run{k + 1}", record and k == 0)
            for n in point_counts
            for k in range(runs)
        ]
        if hardware is not None:
            results = (
                (
                    w[1],
                    run_once(*w[:3], seed=w[3], out_dir=w[4], tag=w[5], progress=progress, hardware=hardware)[
                        0
                    ],
                )
                for w in work
            )
        elif jobs == 1:
            results = (_run_job(w) for w in work)
        else:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            pool = ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))
            results = pool.map(_run_job, work)
        for done, (n, metrics) in enumerate(results, 1):
            finished[n].append(metrics)
            if progress:
                progress(f"{done}/{len(work)} runs; {n} points, RMSE {metrics['rmse']:.2f} px")
        if jobs > 1:
            pool.shutdown()
    finally:
        if progress:
            progress.done()
        for n, res in finished.items():
            if res:
                payload["results"][str(n)] = {"runs": res, "average": _average(res), "paper": PAPER_TABLE4[n]}
        json_file.write_text(json.dumps(payload, indent=1))
    return payload, format_table(
        payload["results"]
    ) + f"\n\nwrote {json_file} and heart_*.csv/.png/.html in {out}"


def _scenario_summary(s: HeartScenario) -> dict:
    return {
        "heart_duration_s": s.heart_duration,
        "approach_time_s": s.approach_time,
        "gain": s.gain,
        "camera_noise_std": s.camera.noise_std,
        "camera_fps": s.camera.fps,
        "gravity": s.plant.gravity,
        "payload_kg": s.plant.payload_mass,
        "laser_to_screen_m": s.laser_to_screen,
        "camera_to_screen_m": s.camera_to_screen,
        "slider_max_rate_m_s": s.slider_max_rate,
    }


class _Progress:
    """A one-line progress display on stderr."""

    def __init__(self):
        self._start = time.monotonic()

    def __call__(self, text: str) -> None:
        print(f"\r[{time.monotonic() - self._start:6.0f} s] {text:60s}", end="", file=sys.stderr, flush=True)

    def done(self) -> None:
        print(file=sys.stderr)
