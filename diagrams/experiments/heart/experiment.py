"""Eye-to-hand heart tracking (paper section 3.3, Table 4), simulated end to end or on the robot.

Scene: the robot stands vertically; a laser on its tip points up (+z) at a horizontal screen; a fixed
camera 0.23 m above the screen looks down at it and sees the laser dot, which is drawn where the beam
meets the screen. Loop, as on the real robot: image -> laser-dot detector -> eye-to-hand servo (pixel error
-> tip velocity through the calibrated map of eq. 31) -> the shared actuation chain (velocity kinematics ->
cable mapper -> sliders) -> the station (tendon plant with gravity, or the Teensy). The map is calibrated
first by a calibration run. The loop closes only through the camera.
"""

import contextlib
import dataclasses
import gc
import time
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.framework import DiagramBuilder

from ckm_drake.heart import centred_heart, tracking_metrics
from ckm_drake.kinematics import Coordinates, bending_to_arc_config, forward_kinematics
from ckm_drake.resolved_rates import ResolvedRateConfig, Task, inverse_kinematics
from ckm_drake.servo import FeatureMeasurement, Gain, ImageToRobotMap, fit_image_to_robot_map
from diagrams import runner
from diagrams.experiments.heart.scenario import HeartScenario
from diagrams.experiments.heart.scene import screen_hides_below, screen_scene
from diagrams.flight import recording
from diagrams.stations import make_station
from diagrams.stations.session import Hardware
from systems.eye_to_hand_servo import EyeToHandServo
from systems.flight_recorder import AnnotationStream
from systems.heart_reference import HeartReference
from systems.laser_dot_detector import LaserDotDetector
from systems.sim_camera import SimCameraConfig


def laser_pose(scenario: HeartScenario) -> np.ndarray:
    """X_TE of the laser on the tip, the same one the plant's "laser" frame has."""
    return scenario.robot.tools.X_TE("laser")


def screen_height(scenario: HeartScenario) -> float:
    """Height of the screen: laser_to_screen above the straight robot's laser [m]."""
    X_WE = forward_kinematics(scenario.robot, np.zeros(6), Coordinates.BENDING) @ laser_pose(scenario)
    return float(X_WE[2, 3]) + scenario.laser_to_screen


def camera_config(scenario: HeartScenario, seed: int, points=None) -> SimCameraConfig:
    """The fixed camera, camera_to_screen above the screen, with this run's noise seed; with the heart's
    ``points`` [px] and a ``render_margin``, rendered again each frame only around them (where the dot
    is, the one thing that moves in its view) unless the scenario gives its own window."""
    xyz = [0.0, 0.0, screen_height(scenario) + scenario.camera_to_screen]
    cam = dataclasses.replace(scenario.camera, seed=seed, xyz=xyz)
    if points is not None and scenario.render_margin > 0 and not cam.render_window:
        p = np.vstack([np.asarray(points, float).reshape(-1, 2), [[cam.cx, cam.cy]]])
        lo, hi = np.floor(p.min(0) - scenario.render_margin), np.ceil(p.max(0) + scenario.render_margin)
        cam.render_window = [max(0.0, lo[0]), max(0.0, lo[1]), min(cam.width, hi[0]), min(cam.height, hi[1])]
    return cam


def _features(m: FeatureMeasurement) -> list[float]:
    return [*(m.pixels[0] if m.valid else [np.nan, np.nan]), float(m.valid)]


def _log_inputs(cam: SimCameraConfig) -> list[runner.LogInput]:
    intrinsics, X_CW = cam.intrinsics(), cam.X_PC().inverse()

    def project(p_WS) -> list[float]:  # where the camera would see the true dot
        if not np.all(np.isfinite(p_WS)):
            return [np.nan, np.nan]
        return list(intrinsics.project((X_CW @ np.asarray(p_WS)).reshape(1, 3))[0])

    return [
        runner.LogInput("target_index", ["target_index"]),
        runner.LogInput("target", ["target_x", "target_y"]),
        runner.LogInput("features", ["dot_x", "dot_y", "valid"], FeatureMeasurement(), _features),
        runner.LogInput("p_WS", ["true_x", "true_y"], convert=project, size=3, topic="/truth/dot_pixel"),
        runner.LogInput("saturated", ["saturated"]),
        *runner.ESTIMATE_INPUTS,
    ]


def annotate(values: dict):
    """The flight log's drawing of the laser dot the detector found (a ring at its centre); None before the
    first frame."""
    m = values["annotation_features"]
    if not np.isfinite(m.time):
        return None
    circles, texts = [], []
    if m.valid:
        u, v = map(float, m.pixels[0])
        circles.append((u, v, 12.0, (0.0, 1.0, 0.0, 1.0)))
        texts.append((u + 9, v, f"dot {m.confidence:.2f}"))
    return m.time, [], circles, texts


def _rates(scenario: HeartScenario) -> dict:
    """The actuation chain's update period [s] and slider speed limit [m/s]."""
    return {"period": 1.0 / scenario.control_rate, "max_rate": scenario.slider_max_rate}


def _controller(builder: DiagramBuilder, station, scenario: HeartScenario, image_map: ImageToRobotMap):
    """The eye-to-hand servo on the shared actuation chain; returns the velocity kinematics."""
    if scenario.controller == "planar_map":
        config, size, posture = ResolvedRateConfig(task=Task.PAPER, rows=[0, 1, 3, 4]), 4, 0.0
    else:  # laser_ray
        config = ResolvedRateConfig(task=Task.LASER_DOT, plane_height=screen_height(scenario))
        size, posture = 2, scenario.posture_gain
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
    vk = runner.add_actuation(
        builder,
        station,
        scenario.robot,
        **_rates(scenario),
        q0=np.zeros(6),
        task=config.task,
        X_TE=laser_pose(scenario),
        config=config,
        posture_gain=posture,
        q_rest=np.zeros(6),
    )
    builder.Connect(servo.GetOutputPort("task_velocity"), vk.GetInputPort("task_velocity"))
    return servo, vk


def build(
    scenario: HeartScenario,
    *,
    seed: int,
    image_map: ImageToRobotMap | None,
    points,
    duration: float | None = None,
    sink=None,
    meshcat: Meshcat | None = None,
    hardware: Hardware | None = None,
    writer=None,
    replay=None,
):
    """Station + detector + controller as a Diagram: with ``image_map`` the closed loop, without it the
    calibration rig, whose ``arc_command`` input takes the arc parameters to hold. The reference visits
    ``points`` in ``duration`` [s] (default: the whole heart's). With ``writer`` (a ``FlightLogWriter``)
    the run is logged; with ``replay`` the station is a log's. Returns (diagram, camera config)."""
    builder = DiagramBuilder()
    cam = camera_config(scenario, seed, points if image_map is not None else None)
    station = builder.AddNamedSystem(
        "station",
        make_station(
            scenario.station,
            scenario.robot,
            scenario.plant,
            cam,
            control_period=1.0 / scenario.control_rate,
            hardware=hardware,
            scene=screen_scene(
                screen_height(scenario),
                hide_robot=scenario.render_margin > 0 and screen_hides_below(cam, screen_height(scenario)),
            ),
            meshcat=meshcat,
            meshcat_publish_period=scenario.meshcat_publish_period,
            replay=replay,
        ),
    )
    frame = 1.0 / cam.fps
    detector = builder.AddNamedSystem("camera0.laser_detector", LaserDotDetector(frame, offset=1e-4))
    builder.Connect(station.GetOutputPort("camera0.rgb_image"), detector.GetInputPort("rgb_image"))
    builder.Connect(station.GetOutputPort("camera0.image_time"), detector.GetInputPort("image_time"))
    reference = builder.AddNamedSystem(
        "reference.heart",
        HeartReference(
            points, scenario.approach_time, duration or scenario.heart_duration, scenario.reference
        ),
    )
    if image_map is None:
        mapper = runner.add_cable_mapper(builder, station, scenario.robot, **_rates(scenario))
        builder.ExportInput(mapper.GetInputPort("arc_parameters"), "arc_command")
        saturated = runner.nan_source(builder, "log.no_servo", 1)
    else:
        servo, vk = _controller(builder, station, scenario, image_map)
        builder.Connect(detector.GetOutputPort("features"), servo.GetInputPort("features"))
        for port in ("desired_feature", "desired_feature_rate"):
            builder.Connect(reference.GetOutputPort(port), servo.GetInputPort(port))
        saturated = vk.GetOutputPort("saturated")
    sources = {
        "features": detector.GetOutputPort("features"),
        "target": reference.GetOutputPort("target"),
        "target_index": reference.GetOutputPort("target_index"),
        "saturated": saturated,
    }
    if sink is not None or writer is not None:
        sources["p_WS"] = (
            station.GetOutputPort("truth.p_WS")
            if station.HasOutputPort("truth.p_WS")
            else runner.nan_source(builder, "log.no_spot_truth", 3)
        )
    if sink is not None:
        logger = builder.AddNamedSystem("log.frames", runner.FrameLogger(_log_inputs(cam), frame, 3e-4, sink))
        for name, port in sources.items():
            builder.Connect(port, logger.GetInputPort(name))
        runner.connect_estimate_logging(builder, station, logger)
    if writer is not None:
        s = scenario
        features = {"annotation_features": FeatureMeasurement()}
        recording.add_recorder(
            builder, station, writer,
            command=builder.GetSubsystemByName("control.cable_mapper").GetOutputPort("slider_setpoints"),
            control_period=1.0 / s.control_rate, status_period=recording.status_period(s, replay),
            sample_period=frame, camera=cam if replay is None else None,
            streams=recording.task_streams(
                [item for item in _log_inputs(cam) if item.name in sources], sources, frame, 3e-4
            ),
            annotations=[(AnnotationStream(features, annotate, frame, 3e-4),
                          {"annotation_features": sources["features"]})],
        )  # fmt: skip
    builder.ExportOutput(detector.GetOutputPort("features"), "features")
    for port in ("hardware.link_ok", "hardware.camera_ok"):
        if station.HasOutputPort(port):
            builder.ExportOutput(station.GetOutputPort(port), port)
    return builder.Build(), cam


def calibrate(scenario: HeartScenario, progress=None, hardware: Hardware | None = None) -> ImageToRobotMap:
    """Moves the tip over a grid, records where the camera sees the dot, fits eq. 31 by least squares.

    The robot coordinates of each pose are what the controller believes: the forward kinematics of the
    commanded arc parameters (the real robot has nothing else); gravity sag and the cables' compliance
    are in the images, so the fit absorbs their linear part and its residual reports the rest.
    """
    diagram, _ = build(scenario, seed=12345, image_map=None, points=np.zeros((1, 2)), hardware=hardware)
    simulator = runner.make_simulator(diagram, scenario.station.on_hardware)
    ctx = simulator.get_mutable_context()
    port = diagram.GetInputPort("arc_command")
    laser = laser_pose(scenario)
    p0 = (forward_kinematics(scenario.robot, np.zeros(6), Coordinates.BENDING) @ laser)[:3, 3]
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
            runner.advance(simulator, diagram, ctx.get_time() + scenario.calibration_settle)
            m = diagram.GetOutputPort("features").Eval(ctx)
            if m.valid:
                pixels.append(m.pixels[0])
                robot_xy.append((forward_kinematics(scenario.robot, arc) @ laser)[:2, 3])
            if progress:
                progress(f"calibration {k + 1}/{len(grid)}")
    if len(pixels) < 3:
        raise RuntimeError(
            f"calibration: the camera saw the laser dot at {len(pixels)} of {len(grid)} poses; 3 needed"
        )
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
    log: str | None = None,
) -> tuple[dict, np.ndarray]:
    """One heart run; writes ``{tag}.csv`` row by row (kept if the run fails) and returns its metrics and
    its rows. ``log`` ('png' or 'jpeg', the colour's format) writes ``{tag}.mcap``, the flight log, also
    when the run fails."""
    points, duration = reference_points(scenario, num_points)
    end = scenario.approach_time + duration
    cam = camera_config(scenario, seed)
    columns = runner.log_columns(_log_inputs(cam))
    top = screen_height(scenario) + scenario.camera_to_screen  # the camera above the screen
    meshcat = runner.new_meshcat(record, frame=([-0.2, -0.2, 0.0], [0.2, 0.2, top]))
    log_path = out_dir / f"{tag}.mcap"
    with (
        runner.csv_log(out_dir / f"{tag}.csv", columns) as (sink, rows),
        open_run_log(log_path, scenario, num_points, image_map, seed, tag, log) as writer,
    ):
        diagram, _ = build(
            scenario,
            seed=seed,
            image_map=image_map,
            points=points,
            duration=duration,
            sink=sink,
            meshcat=meshcat,
            hardware=hardware,
            writer=writer,
        )
        simulator = runner.make_simulator(diagram, scenario.station.on_hardware)
        wall = time.perf_counter()
        try:
            with (
                runner.meshcat_recording(meshcat, out_dir / f"{tag}.html"),
                hardware.armed() if hardware else contextlib.nullcontext(),
            ):
                runner.advance(simulator, diagram, end, tag=tag, progress=progress)
        finally:
            wall = time.perf_counter() - wall
    data = np.array(rows, float).reshape(-1, len(columns))
    metrics = heart_metrics(data, columns, len(points))
    metrics.update(
        {
            "seed": seed,
            "points": int(len(points)),
            "wall_s": wall,
            "real_time_factor": end / wall,
            "csv": str(out_dir / f"{tag}.csv"),
            "log": str(log_path) if log else None,
        }
    )
    del diagram, simulator
    gc.collect()
    return metrics, data


def reference_points(scenario: HeartScenario, num_points: int) -> tuple[np.ndarray, float]:
    """The heart's points [px] (its ``first_points`` only, where the scenario says) and the time the
    reference takes over them [s]: the first points at the whole heart's pace."""
    intr = scenario.camera.intrinsics()
    points = centred_heart(num_points, (intr.cx, intr.cy))
    if scenario.first_points:
        points = points[: scenario.first_points]
    return points, scenario.heart_duration * len(points) / num_points


def open_run_log(path: Path, scenario: HeartScenario, num_points: int, image_map: ImageToRobotMap, seed: int,
                 tag: str, colour_format, replay=None):  # fmt: skip
    """The run's flight log (None without ``colour_format``), with the calibration a replay needs."""
    run = {
        "case": {"points": num_points}, "seed": seed, "tag": tag,
        "image_map": {"R": np.asarray(image_map.R).tolist(), "T": np.asarray(image_map.T).tolist(),
                      "residual_rms_m": image_map.residual_rms},
    }  # fmt: skip
    cam = camera_config(scenario, seed)
    return recording.trial_log(path, "heart", scenario, run, colour_format, replay=replay, camera=cam)


def replay_run(scenario: HeartScenario, run: dict, replay, out_dir: Path, end: float) -> Path:
    """The logged run's detector and controller against the log (``replay``, a replay station's input),
    open loop, to ``end`` [s]; its own log is ``out_dir/replay.mcap`` (returned)."""
    num_points, seed = int(run["case"]["points"]), int(run["seed"])
    m = run["image_map"]
    image_map = ImageToRobotMap(np.array(m["R"]), np.array(m["T"]), m["residual_rms_m"])
    points, duration = reference_points(scenario, num_points)
    path = out_dir / "replay.mcap"
    with open_run_log(path, scenario, num_points, image_map, seed, "replay", "png", replay) as writer:
        diagram, _ = build(
            scenario, seed=seed, image_map=image_map, points=points, duration=duration, writer=writer,
            replay=replay,
        )  # fmt: skip
        simulator = runner.make_simulator(diagram, on_hardware=False)
        runner.advance(simulator, diagram, end)
    return path


def heart_metrics(data: np.ndarray, columns: list[str], num_points: int) -> dict:
    """Table 4's figures over the frames from the first target to the last, and the estimate's error."""
    col = {c: data[:, k] for k, c in enumerate(columns)}
    on_heart = (col["target_index"] >= 0) & (col["target_index"] < num_points)
    tracked = on_heart & (col["valid"] > 0)
    target = np.stack([col["target_x"], col["target_y"]], 1)
    dot = np.stack([col["dot_x"], col["dot_y"]], 1)
    true = np.stack([col["true_x"], col["true_y"]], 1)
    if not tracked.any():
        raise RuntimeError("the camera never saw the laser dot during the heart: no frames to measure")
    metrics = tracking_metrics(dot[tracked] - target[tracked])
    true_e = true[tracked] - target[tracked]
    det_e = dot[tracked] - true[tracked]
    has_truth = np.isfinite(true_e).all(1).any()
    metrics.update(
        {
            "missed_frames": int(on_heart.sum() - tracked.sum()),
            "true_rmse": float(np.sqrt(np.nanmean(np.sum(true_e**2, 1)))) if has_truth else None,
            "detection_rmse": float(np.sqrt(np.nanmean(np.sum(det_e**2, 1)))) if has_truth else None,
            "saturated_frames": int(np.nansum(col["saturated"][tracked])),
            "estimate_error": runner.estimate_error(data, columns),
        }
    )
    return metrics
