"""Eye-in-hand unplug and plug-in (paper section 3.4, Table 5), simulated end to end or on the robot.

Scene (``scene.py``): a NEMA 1-15 receptacle on a wall in front of the robot; the plug in it (unplug) or in
the gripper's jaws (plug-in); the D435i and the gripper on the tip, each at its own pose. Loop, as on the
robot: colour image -> YOLO -> tracking point with depth (``TargetTracker``) -> task sequencer (phases,
IBVS, stroke, valve) -> camera twist to the base (eq. 32-34, with the slider-based tip estimate) -> the
shared actuation chain -> the station. The gripper's valve rides on the set-point frame.
"""

import contextlib
import dataclasses
import time
from pathlib import Path

import cv2
import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Gain

from ckm_drake.plug_task import Phase, PlugTaskConfig
from ckm_drake.resolved_rates import ResolvedRateConfig, Task
from ckm_drake.socket_plug import BLADE_LENGTH, SocketLook, plug_parts
from ckm_drake.target_measurement import TargetMeasurement
from ckm_drake.yolo import YoloModel
from diagrams import runner
from diagrams.experiments.detector import model_meta
from diagrams.experiments.plug.scenario import PlugScenario
from diagrams.experiments.plug.scene import R_PH, X_PH, PlugScene
from diagrams.experiments.plug.trial import X_TC, X_TG, Trial, draw_trial, target_offset
from diagrams.flight import recording
from diagrams.stations import make_station
from diagrams.stations.session import Hardware
from systems.camera_twist_to_base import CameraTwistToBase
from systems.flight_recorder import AnnotationStream
from systems.plug_task_sequencer import PlugTaskSequencer
from systems.target_tracker import TargetTracker
from systems.yolo_detector import DetectionResult, YoloDetector


def held_plug_mask(scenario: PlugScenario, cam, margin_px: int = 6, X_GH=None) -> np.ndarray:
    """Where the camera sees the plug held in the jaws at their nominal grip (it rides with the camera), or
    held off it by ``X_GH``: the projected hull of its body and blades, grown by ``margin_px``."""
    intr = cam.intrinsics()
    X_GH = RigidTransform() if X_GH is None else X_GH
    X_CP = X_TC(scenario).inverse() @ X_TG(scenario) @ X_GH @ X_PH(scenario.socket).inverse()
    corners = []
    for part in plug_parts(scenario.socket, SocketLook()):
        if not part.collide:
            continue  # the cable stub points away, behind the jaws
        half = np.array(part.shape.size()) / 2
        for sign in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T:
            p_C = X_CP.multiply(part.X.multiply(sign * half))
            if p_C[2] > 0.005:
                corners.append(intr.project(p_C))
    mask = np.zeros((cam.height, cam.width), np.uint8)
    if corners:
        hull = cv2.convexHull(np.round(np.array(corners)).astype(np.int32))
        cv2.fillConvexPoly(mask, hull, 1)
        mask = cv2.dilate(mask, np.ones((2 * margin_px + 1,) * 2, np.uint8))
    return mask.astype(bool)


def align_standoff(scenario: PlugScenario, task: str) -> float:
    """The align phase's standoff: the scenario's, or, unplug, more where the plug's back face would be
    nearer the camera than its depth's minimum range (plus 15 mm) at the align phase's goal: that servo
    reads the face's Z from the depth image (plug-in's, from the slots' spacing, has no such limit)."""
    if task != "unplug":
        return scenario.standoff
    X_CG = (X_TC(scenario).inverse() @ X_TG(scenario)).GetAsMatrix4()
    z_at_grip = (X_CG @ [0.0, 0.0, target_offset(scenario, task), 1.0])[2]
    needed = (scenario.camera.depth_min_range + 0.015 - z_at_grip) / X_CG[2, 2]
    return max(scenario.standoff, float(needed))


def task_config(scenario: PlugScenario, task: str) -> PlugTaskConfig:
    """The sequencer's settings: every field the scenario has under the same name, and what comes from
    the rig (the camera's intrinsics, the gripper in the camera, the align's standoff and the stroke)."""
    s = scenario
    standoff = align_standoff(s, task)
    shared = {f.name: getattr(s, f.name) for f in dataclasses.fields(PlugTaskConfig) if hasattr(s, f.name)}
    return PlugTaskConfig(**shared | {
        "task": task,
        "intrinsics": s.camera.intrinsics(),
        "X_CG": (X_TC(s).inverse() @ X_TG(s)).GetAsMatrix4(),
        "target_offset": target_offset(s, task),
        "R_GR": R_PH.matrix().T,
        "standoff": standoff,
        "stroke": standoff + (s.press if task == "plugin" else 0.0),
        "grip_wait": s.gripper.delay + 0.3,
    })  # fmt: skip


def log_inputs() -> list[runner.LogInput]:
    """The CSV's columns, and (but the estimate, which every log has) the flight log's task streams."""
    return [
        runner.LogInput("phase", ["phase"]),
        runner.LogInput("feature_error", ["du_px", "dv_px", "dz_m", "axis_rad", "roll_rad"]),
        runner.LogInput("saturated", ["saturated"]),
        runner.LogInput("V_C", ["vx", "vy", "vz", "wx", "wy", "wz"]),
        runner.LogInput("valve", ["valve"], topic="/robot/valve"),
        runner.LogInput("grasp", ["grasp"], topic="/truth/grasp"),
        runner.LogInput("insertion_depth", ["insertion_m"], topic="/truth/insertion_depth"),
        *runner.ESTIMATE_INPUTS,
    ]


_CLASS_COLOURS = {"socket": (0.2, 0.6, 1.0, 1.0), "plug": (1.0, 0.5, 0.1, 1.0)}


def annotate(values: dict):
    """The flight log's drawing of what the perception found in a frame: YOLO's boxes (when they are of the
    tracked frame), the tracked box in yellow and the tracking point; None before the first frame."""
    target, found = values["annotation_target"], values["annotation_detections"]
    if not np.isfinite(target.time):
        return None
    boxes, circles, texts = [], [], []
    if found.image_time == target.time:
        for d in found.detections:
            boxes.append((*map(float, d.box), _CLASS_COLOURS.get(d.class_name, (1, 1, 1, 1))))
            texts.append((float(d.box[0]), float(d.box[1]) - 4, f"{d.class_name} {d.score:.2f}"))
    if np.all(np.isfinite(target.box)):
        boxes.append((*map(float, target.box), (1.0, 1.0, 0.0, 1.0)))
    if target.valid:
        circles.append((*map(float, target.pixel), 10.0, (0.0, 1.0, 0.0, 1.0)))
        texts.append(
            (
                float(target.pixel[0]) + 8,
                float(target.pixel[1]),
                f"Z {target.depth * 1000:.0f} mm ({target.depth_source})",
            )
        )
    return target.time, boxes, circles, texts


def build(
    scenario: PlugScenario,
    trial: Trial,
    model: YoloModel,
    *,
    sink=None,
    meshcat=None,
    hardware=None,
    writer=None,
    replay=None,
):
    """Station + detector + tracker + sequencer + actuation as a Diagram; returns (diagram, scene). With
    ``writer`` (a ``FlightLogWriter``) the run is logged; with ``replay`` the station is a log's."""
    s = scenario
    builder = DiagramBuilder()
    cam = dataclasses.replace(s.camera, seed=trial.seed)
    scene = PlugScene(
        s.socket,
        s.gripper,
        trial.X_WR,
        trial.look,
        retention_force=s.retention_force,
        X_GH_held=trial.X_GH_held,
    )
    station = builder.AddNamedSystem(
        "station",
        make_station(
            s.station, s.robot, s.plant, cam, control_period=1.0 / s.control_rate, hardware=hardware,
            scene=scene, meshcat=meshcat, meshcat_publish_period=s.meshcat_publish_period, replay=replay,
        ),
    )  # fmt: skip
    frame = 1.0 / cam.fps
    target = "plug" if trial.task == "unplug" else "socket"
    # on the wall clock a slow frame must not stall it; a replay, or a camera that plays a log on the
    # diagram's clock, runs in step with its frames
    clocked = replay is not None or getattr(getattr(hardware, "camera", None), "clocked", False)
    mode = "thread" if s.station.on_hardware and not clocked else "sync"
    detector = builder.AddNamedSystem(
        "camera0.yolo", YoloDetector(model, target, period=frame * s.detect_every, offset=1e-4, mode=mode)
    )
    builder.Connect(station.GetOutputPort("camera0.rgb_image"), detector.GetInputPort("rgb_image"))
    builder.Connect(station.GetOutputPort("camera0.image_time"), detector.GetInputPort("image_time"))
    mask = held_plug_mask(s, cam) if trial.task == "plugin" else None
    tracker = builder.AddNamedSystem(
        "camera0.tracker",
        TargetTracker(
            cam.intrinsics(),
            target,
            s.socket.plug_body[0],
            period=frame,
            mask=mask,
            min_range=cam.depth_min_range,
        ),  # fmt: skip
    )
    builder.Connect(station.GetOutputPort("camera0.rgb_image"), tracker.GetInputPort("rgb_image"))
    if station.HasOutputPort("camera0.depth_image"):
        builder.Connect(station.GetOutputPort("camera0.depth_image"), tracker.GetInputPort("depth_image"))
    builder.Connect(detector.GetOutputPort("detections"), tracker.GetInputPort("detections"))
    builder.Connect(station.GetOutputPort("camera0.image_time"), tracker.GetInputPort("image_time"))
    sequencer = builder.AddNamedSystem(
        "control.sequencer", PlugTaskSequencer(task_config(s, trial.task), X_TC(s), period=frame)
    )
    builder.Connect(tracker.GetOutputPort("target"), sequencer.GetInputPort("target"))
    builder.Connect(station.GetOutputPort("robot.X_WT"), sequencer.GetInputPort("X_WT"))
    to_base = builder.AddNamedSystem("control.camera_twist_to_base", CameraTwistToBase(X_TC(s)))
    builder.Connect(sequencer.GetOutputPort("V_C"), to_base.GetInputPort("V_C"))
    builder.Connect(station.GetOutputPort("robot.X_WT"), to_base.GetInputPort("X_WT"))
    vk = runner.add_actuation(
        builder, station, s.robot, period=1.0 / s.control_rate, max_rate=s.slider_max_rate, q0=trial.q_start,
        task=Task.GEOMETRIC, X_TE=X_TC(s).GetAsMatrix4(), config=ResolvedRateConfig(task=Task.GEOMETRIC),
    )  # fmt: skip
    builder.Connect(to_base.GetOutputPort("V_WC"), vk.GetInputPort("task_velocity"))
    saturated = vk.GetOutputPort("saturated")
    builder.Connect(sequencer.GetOutputPort("valve"), station.GetInputPort("gripper.valve"))
    # the estimate carries the plug while the jaws are closed on it (the controller's belief, not the truth)
    held = builder.AddNamedSystem("control.held_mass", Gain(s.socket.plug_mass, 1))
    builder.Connect(sequencer.GetOutputPort("valve"), held.get_input_port())
    builder.Connect(held.get_output_port(), station.GetInputPort("robot.held_mass"))
    # no image taken in the phases that use none (both stations have the input: the tip camera is sampled)
    builder.Connect(sequencer.GetOutputPort("camera_enabled"), station.GetInputPort("camera0.enabled"))
    for port in ("phase", "task_state", "valve"):
        builder.ExportOutput(sequencer.GetOutputPort(port), port)
    for port in ("truth.grasp", "truth.insertion_depth", "truth.grasp_error", "truth.body_poses"):
        if station.HasOutputPort(port):
            builder.ExportOutput(station.GetOutputPort(port), port)
    sources = {name: sequencer.GetOutputPort(name) for name in ("phase", "feature_error", "V_C", "valve")}
    sources["saturated"] = saturated
    for name in ("grasp", "insertion_depth"):
        sources[name] = (
            station.GetOutputPort(f"truth.{name}")
            if station.HasOutputPort(f"truth.{name}")
            else runner.nan_source(builder, f"log.no_{name}", 1)
        )
    if sink is not None:
        logger = builder.AddNamedSystem("log.frames", runner.FrameLogger(log_inputs(), frame, 4e-4, sink))
        for name, port in sources.items():
            builder.Connect(port, logger.GetInputPort(name))
        runner.connect_estimate_logging(builder, station, logger)
    if writer is not None:
        task = [item for item in log_inputs() if item.name in sources]
        annotations = AnnotationStream(
            {"annotation_target": TargetMeasurement(), "annotation_detections": DetectionResult()}, annotate,
            frame, 4e-4,
        )  # fmt: skip
        recording.add_recorder(
            builder, station, writer,
            command=builder.GetSubsystemByName("control.cable_mapper").GetOutputPort("slider_setpoints"),
            control_period=1.0 / s.control_rate, status_period=recording.status_period(s, replay),
            sample_period=frame,
            camera=cam if replay is None else None,
            streams=recording.task_streams(task, sources, frame, 4e-4),
            annotations=[(annotations, {
                "annotation_target": tracker.GetOutputPort("target"),
                "annotation_detections": detector.GetOutputPort("detections"),
            })],
        )  # fmt: skip
    for port in ("hardware.link_ok", "hardware.camera_ok"):
        if station.HasOutputPort(port):
            builder.ExportOutput(station.GetOutputPort(port), port)
    return builder.Build(), scene


def _initial_plug_pose(diagram, context, scene: PlugScene, trial: Trial) -> None:
    """Unplug: the plug fully in its receptacle, the grip off. Plug-in: in the jaws, the grip on."""
    plant = diagram.GetSubsystemByName("station").GetSubsystemByName("plant")
    plant_context = plant.GetMyMutableContextFromRoot(context)
    if trial.task == "unplug":
        X_WP = trial.X_WR @ RigidTransform([0.0, 0.0, 1e-4])
        scene.set_grasp(plant_context, False)
    else:
        X_WG = plant.CalcRelativeTransform(
            plant_context, plant.world_frame(), plant.GetFrameByName("gripper")
        )
        X_WP = X_WG @ trial.X_GH_held @ X_PH(scene.params).inverse()
        scene.gripper.start_closed(scene.gripper.GetMyMutableContextFromRoot(context))
        scene.set_grasp(plant_context, True)
    plant.SetFreeBodyPose(plant_context, scene.plug, X_WP)


def run_trial(scenario: PlugScenario, task: str, seed: int, model: YoloModel, *, out_dir: Path, tag: str,
              record: bool = False, progress=None, hardware: Hardware | None = None,
              max_time: float | None = None, probe=None, log: str | None = None):  # fmt: skip
    """One trial; writes ``{tag}.csv`` as it goes; returns (its result, its rows). On the robot
    (``hardware``) the robot is enabled for the trial only, and nothing measures the outcome: the result
    says so. ``max_time`` [s] cuts the trial short (a benchmark's first seconds; judged where it stops).
    ``probe(diagram, context, scene)``, if given, is called every control period (``scripts/probe_plug.py``
    logs the truth with it). ``log`` ('png' or 'jpeg', the colour's format) writes ``{tag}.mcap``, the
    flight log, also when the trial fails."""
    trial = draw_trial(scenario, task, seed)
    columns = runner.log_columns(log_inputs())
    meshcat = runner.new_meshcat(record, frame=([-0.1, -0.2, 0.0], [0.5, 0.2, 0.7]))
    log_path = out_dir / f"{tag}.mcap"
    with (
        runner.csv_log(out_dir / f"{tag}.csv", columns) as (sink, rows),
        open_trial_log(log_path, scenario, task, seed, tag, log) as writer,
    ):
        diagram, scene = build(
            scenario, trial, model, sink=sink, meshcat=meshcat, hardware=hardware, writer=writer
        )
        simulator = runner.make_simulator(diagram, scenario.station.on_hardware)
        context = simulator.get_mutable_context()
        simulated = hardware is None
        if simulated:
            _initial_plug_pose(diagram, context, scene, trial)
            scene.update(context)
        ended = {}

        def after_chunk(ctx) -> bool:
            if simulated:
                scene.update(ctx)
            if probe is not None:
                probe(diagram, ctx, scene)
            phase = Phase(int(diagram.GetOutputPort("phase").Eval(ctx)[0]))
            if phase in (Phase.DONE, Phase.FAILED):
                ended.setdefault("t", ctx.get_time())
                return ctx.get_time() >= ended["t"] + 0.5  # half a second more: a plug that drops has dropped
            return False

        end = scenario.settle + 6 * scenario.phase_timeout
        end = min(end, max_time) if max_time else end
        wall = time.perf_counter()
        with (
            runner.meshcat_recording(meshcat, out_dir / f"{tag}.html"),
            hardware.armed() if hardware else contextlib.nullcontext(),
        ):
            runner.advance(
                simulator, diagram, end, tag=tag, progress=progress,
                chunk=1.0 / scenario.control_rate if simulated else 0.1, after_chunk=after_chunk,
            )  # fmt: skip
        wall = time.perf_counter() - wall
        state = diagram.GetOutputPort("task_state").Eval(context)
        if simulated:
            depth = float(diagram.GetOutputPort("truth.insertion_depth").Eval(context)[0])
            grasp = bool(diagram.GetOutputPort("truth.grasp").Eval(context)[0] > 0.5)
            grasp_error = diagram.GetOutputPort("truth.grasp_error").Eval(context)
        else:
            depth, grasp, grasp_error = np.nan, False, np.full(3, np.nan)
    data = np.array(rows, float).reshape(-1, len(columns))
    if simulated:
        result = judge(task, state, depth, grasp, data, columns)
    else:  # nothing on the robot measures where the plug is: the operator judges the video
        failed = Phase(int(state.phase)) is Phase.FAILED
        result = {"success": False, "reason": state.reason if failed else "not measured on the robot"}
    result.update(
        {
            "seed": seed,
            "time_s": (ended.get("t", context.get_time()) - scenario.settle) if result["success"] else None,
            "sim_time_s": context.get_time(),
            "wall_s": wall,
            "real_time_factor": context.get_time() / wall,
            "phase_reached": Phase(int(state.phase)).name.lower(),
            "insertion_depth_mm": depth * 1000 if np.isfinite(depth) else None,
            "max_insertion_mm": float(np.nanmax(data[:, columns.index("insertion_m")], initial=0.0)) * 1000
            if simulated else None,
            "grasp_error": {
                "lateral_mm": _scaled(grasp_error[0], 1e3),
                "axial_mm": _scaled(grasp_error[1], 1e3),
                "angle_deg": _scaled(grasp_error[2], 180 / np.pi),
            },
            "estimate_error": runner.estimate_error(data, columns, scenario.settle, Phase),
            "csv": str(out_dir / f"{tag}.csv"),
            "log": str(log_path) if log else None,
        }
    )  # fmt: skip
    return result, data


def open_trial_log(path: Path, scenario: PlugScenario, task: str, seed: int, tag: str, colour_format,
                   replay=None):  # fmt: skip
    """The trial's flight log (None without ``colour_format``), closed however the trial ends."""
    run = {"case": {"task": task}, "seed": seed, "tag": tag}
    return recording.trial_log(path, "plug", scenario, run, colour_format, replay=replay)


def replay_trial(
    scenario: PlugScenario, run: dict, replay, model: YoloModel, out_dir: Path, end: float
) -> Path:
    """The logged trial's perception and controller against the log (``replay``, a replay station's
    input), open loop, to ``end`` [s]; its own log is ``out_dir/replay.mcap`` (returned)."""
    task, seed = run["case"]["task"], int(run["seed"])
    trial = draw_trial(scenario, task, seed)
    path = out_dir / "replay.mcap"
    with open_trial_log(path, scenario, task, seed, "replay", "png", replay) as writer:
        diagram, _ = build(scenario, trial, model, writer=writer, replay=replay)
        simulator = runner.make_simulator(diagram, on_hardware=False)
        runner.advance(simulator, diagram, end)
    return path


def _scaled(value, scale: float) -> float | None:
    return float(value) * scale if np.isfinite(value) else None


def judge(task: str, state, depth: float, grasp: bool, data, columns) -> dict:
    """Success and the failure's reason, from the physical end state (the truth) and the task's phases."""
    phase = Phase(int(state.phase))
    if phase is Phase.FAILED:
        return {"success": False, "reason": state.reason}
    closings = np.diff(data[:, columns.index("valve")]) if len(data) > 1 else np.zeros(0)
    if task == "unplug":
        if grasp and depth <= 0.0:
            return {"success": True, "reason": ""}
        if not grasp and np.nanmax(data[:, columns.index("grasp")], initial=0) < 0.5 and closings.any():
            return {"success": False, "reason": "missed grasp"}
        if grasp:
            return {"success": False, "reason": "jam"}  # held, but still in the receptacle
        return {"success": False, "reason": "drop"}
    if depth >= 0.9 * BLADE_LENGTH and not grasp:
        return {"success": True, "reason": ""}
    entered = np.nanmax(data[:, columns.index("insertion_m")], initial=0.0) > 0.0
    if depth <= 0.0 and not grasp and not entered:
        return {"success": False, "reason": "drop"}  # let go with the blades beside the slots
    return {"success": False, "reason": "jam"}  # in part of the way and stopped


def load_model(path: Path, scenario: PlugScenario) -> YoloModel:
    """The detector: an ONNX file with its ``model.json`` (classes and input size) beside it."""
    classes, input_size = model_meta(path)
    return YoloModel(path, classes, input_size=input_size or 320, score_threshold=scenario.detector_threshold)
