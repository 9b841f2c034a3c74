"""The robot calibration session (``ckm calibrate robot``): the robot visits static poses in front of a
fixed ChArUco board, each held until it settles, and the tip camera's view of the board is taken with the
sliders' positions; then the fit (``ckm_drake/robot_calibration.py``) explains the views.

The session runs one station Diagram, the simulated one (the plant built from the ``--plant-robot``, the
board in its scene) or the hardware one, and logs each view to MCAP: its image, the sliders, the
set-points and, in simulation, the true tip pose. A fit reruns from such a log without the robot.
"""

import contextlib
import dataclasses
import math
import tempfile
from pathlib import Path

import numpy as np
from pydrake.geometry import GeometryInstance, IllustrationProperties, MakePhongIllustrationProperties
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from ckm_drake import flight_log
from ckm_drake import robot_calibration as rc
from ckm_drake.camera_calibration import Board
from ckm_drake.declared import check, param
from ckm_drake.params import RobotParams, ToolMount
from ckm_drake.plant import PlantParams
from diagrams import runner
from diagrams.calibration.board_views import board_geometry, board_properties
from diagrams.stations import StationConfig, make_station
from systems.sim_camera import SimCameraConfig

VIEW = "/calibration/view"
"""Each view's JSON: its index, the set-points, the sliders' positions, the corners found, held out or
not, and (simulation) the true tip pose; its image is the ``/camera0/color`` message at the same time."""


def _robot() -> RobotParams:
    from diagrams.experiments.plug.scenario import _robot as eye_in_hand

    return eye_in_hand()


def _camera() -> SimCameraConfig:
    return SimCameraConfig(noise_std=2.0, parent_frame="camera")


@dataclasses.dataclass
class BoardSpec:
    """The ChArUco board fixed in the scene, and where it is (the robot's base frame)."""

    columns: int = param(9, unit="", range=(3, 40))
    rows: int = param(7, unit="", range=(3, 40))
    square: float = param(0.03, unit="m", range=(0.005, 0.5))
    marker: float = param(0.022, unit="m", range=(0.002, 0.5))
    dictionary: str = "DICT_5X5_100"
    centre: list[float] = dataclasses.field(default_factory=lambda: [0.75, 0.0, 0.45])
    """The board's centre [m]."""
    facing: list[float] = dataclasses.field(default_factory=lambda: [-1.0, 0.0, 0.0])
    """The direction its printed face looks (towards the robot)."""
    across: list[float] = dataclasses.field(default_factory=lambda: [0.0, -1.0, 0.0])
    """The direction of its columns (x); its rows run along facing x across."""

    def board(self) -> Board:
        return Board("charuco", self.columns, self.rows, self.square, self.marker, self.dictionary)

    def X_WB(self) -> np.ndarray:
        """The board's frame (origin at its first square's corner, z out of its back) in the base."""
        z = -np.asarray(self.facing, float)
        if not np.linalg.norm(z) > 0:
            raise ValueError(f"board.facing = {self.facing}; allowed: a non-zero direction")
        z /= np.linalg.norm(z)
        x = np.asarray(self.across, float)
        x = x - (x @ z) * z
        if not np.linalg.norm(x) > 1e-6:
            raise ValueError(f"board.across = {self.across}; allowed: a direction not along board.facing")
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        w, h = self.board().size_m
        X = np.eye(4)
        X[:3, :3] = R
        X[:3, 3] = np.asarray(self.centre, float) - R[:, 0] * w / 2 - R[:, 1] * h / 2
        return X

    def inner_corners(self) -> np.ndarray:
        """The ChArUco corners on the board [m] (z = 0)."""
        return np.array(
            [
                [i * self.square, j * self.square, 0.0]
                for j in range(1, self.rows)
                for i in range(1, self.columns)
            ]
        )


@dataclasses.dataclass
class RobotCalibrationScenario:
    """Every setting of a robot calibration session (``ckm calibrate robot --scenario FILE``)."""

    station: StationConfig = dataclasses.field(default_factory=StationConfig)
    robot: RobotParams = dataclasses.field(default_factory=_robot)
    """The model: the robot description the fit starts from (``--robot``)."""
    plant: PlantParams = dataclasses.field(default_factory=PlantParams)
    """The simulated robot (``plant.robot_file``: ``--plant-robot``)."""
    camera: SimCameraConfig = dataclasses.field(default_factory=_camera)
    """The tip camera (its intrinsics from ``ckm calibrate camera``)."""
    board: BoardSpec = dataclasses.field(default_factory=BoardSpec)
    poses: int = param(24, unit="", range=(8, 500))
    held_out: float = param(0.25, unit="", range=(0.1, 0.5))
    """The fraction of the poses held out of the fit, for the tip error."""
    settle: float = param(1.0, unit="s", range=(0.1, 30.0))
    """How long each pose is held before the camera looks [s]."""
    still_px: float = param(0.1, unit="px", range=(0.01, 10.0))
    """Then the pose is held until no corner of the board moves more than this in ``still_period``."""
    still_period: float = param(0.3, unit="s", range=(0.05, 5.0))
    max_settle: float = param(8.0, unit="s", range=(0.5, 60.0))
    """The longest a pose is held after ``settle`` before its view is taken anyway (``moved_px`` says)."""
    slider_rate: float = param(0.02, unit="m/s", range=(0.001, 0.08))
    """How fast the sliders move between poses [m/s]."""
    max_release: float = param(0.002, unit="m", range=(0.0, 0.005))
    """How far a pose lets out one module's three cables together [m] (see ``choose_poses``)."""
    min_corners: int = param(12, unit="", range=(6, 1000))
    """Fewer corners than this: the view is not used."""
    control_rate: float = param(100.0, unit="Hz", range=(10.0, 1000.0))


def validate_scenario(s: RobotCalibrationScenario) -> None:
    check(s)
    if s.camera.parent_frame != "camera":
        raise ValueError(f"camera.parent_frame = {s.camera.parent_frame!r}; allowed: 'camera' (on the tip)")
    if s.camera.depth:
        raise ValueError("camera.depth = true; allowed: false (the fit reads colour only)")
    if not 0 < s.board.marker < s.board.square:
        raise ValueError(f"board.marker = {s.board.marker}; allowed: above 0 and below board.square")
    s.board.X_WB()


def opencv_camera(camera: SimCameraConfig) -> rc.Camera:
    """The tip camera's pinhole in OpenCV's pixel convention (the config's principal point is Drake's)."""
    return rc.Camera(camera.fx, camera.fy, camera.cx - 0.5, camera.cy - 0.5)


def X_TC(robot: RobotParams, camera: SimCameraConfig) -> np.ndarray:
    """The camera's optical frame on the tip plate: the tool mount's, then the camera config's offset."""
    return robot.tools.camera.X_TE() @ camera.X_PC().GetAsMatrix4()


def plan(s: RobotCalibrationScenario, seed: int) -> list[np.ndarray]:
    """The session's set-points: poses from which the model sees the board."""
    return rc.choose_poses(
        s.robot, opencv_camera(s.camera), (s.camera.width, s.camera.height), X_TC(s.robot, s.camera),
        s.board.X_WB(), s.board.inner_corners(), s.poses, seed=seed, max_release=s.max_release,
    )  # fmt: skip


class BoardScene:
    """The station scene of the simulated session: the printed board, anchored where ``board`` says."""

    def __init__(self, board: BoardSpec, folder: Path):
        self._board, self._folder = board, folder

    def __call__(self, builder: DiagramBuilder, ckm) -> None:
        texture, box, X_BG = board_geometry(self._board.board(), self._folder)
        scene_graph = ckm.scene_graph
        source = scene_graph.RegisterSource("calibration_board")
        X_WG = RigidTransform(self._board.X_WB()) @ X_BG
        instance = GeometryInstance(X_WG, box, "calibration_board")
        instance.set_perception_properties(board_properties(texture))
        illustration: IllustrationProperties = MakePhongIllustrationProperties([0.9, 0.9, 0.9, 1.0])
        instance.set_illustration_properties(illustration)
        scene_graph.RegisterAnchoredGeometry(source, instance)


def build(s: RobotCalibrationScenario, folder: Path, hardware=None):
    """The station with its ports exported: ``robot.slider_command`` in; ``robot.slider_status``,
    ``camera0.rgb_image``, ``camera0.image_time`` out, and in simulation ``camera0.enabled`` in and
    ``truth.X_WT`` out."""
    builder = DiagramBuilder()
    station = builder.AddNamedSystem(
        "station",
        make_station(s.station, s.robot, s.plant, s.camera, control_period=1.0 / s.control_rate,
                     hardware=hardware, scene=BoardScene(s.board, folder)),
    )  # fmt: skip
    builder.ExportInput(station.GetInputPort("robot.slider_command"), "robot.slider_command")
    for port in ("robot.slider_status", "camera0.rgb_image", "camera0.image_time", "truth.X_WT",
                 "hardware.link_ok", "hardware.camera_ok"):  # fmt: skip
        if station.HasOutputPort(port):
            builder.ExportOutput(station.GetOutputPort(port), port)
    if station.HasInputPort("camera0.enabled"):
        builder.ExportInput(station.GetInputPort("camera0.enabled"), "camera0.enabled")
    return builder.Build()


def collect(
    s: RobotCalibrationScenario, set_points, *, writer=None, hardware=None, progress=None
) -> list[dict]:
    """Visits ``set_points`` one after the other (each ramped at ``slider_rate``, held ``settle``) and
    takes a view at each; returns each view's record (``VIEW``'s JSON with its ``rgb`` image)."""
    board = s.board.board()
    records = []
    with tempfile.TemporaryDirectory() as tmp:
        diagram = build(s, Path(tmp), hardware)
        simulator = runner.make_simulator(diagram, s.station.on_hardware)
        ctx = simulator.get_mutable_context()
        command = diagram.GetInputPort("robot.slider_command")
        camera_on = (
            diagram.GetInputPort("camera0.enabled") if diagram.HasInputPort("camera0.enabled") else None
        )
        now = np.array(s.robot.sliders.home, float)
        command.FixValue(ctx, now)
        if camera_on is not None:
            camera_on.FixValue(ctx, [0.0])
        simulator.Initialize()
        dt = 1.0 / s.control_rate

        def look():
            """A frame taken from now on: (rgb, its time, the board's corners found)."""
            asked = ctx.get_time()
            if camera_on is not None:
                camera_on.FixValue(ctx, [1.0])
            stamp = diagram.GetOutputPort("camera0.image_time").Eval(ctx)[0]
            while not stamp > asked and ctx.get_time() < asked + 2.0:
                runner.advance(simulator, diagram, ctx.get_time() + 1.0 / s.camera.fps)
                stamp = diagram.GetOutputPort("camera0.image_time").Eval(ctx)[0]
            if camera_on is not None:
                camera_on.FixValue(ctx, [0.0])
            rgb = np.array(diagram.GetOutputPort("camera0.rgb_image").Eval(ctx).data[:, :, :3])
            return rgb, float(stamp), board.detect(rgb) if rgb.size else None

        with hardware.armed() if hardware else contextlib.nullcontext():
            for k, target in enumerate(set_points):
                steps = max(1, math.ceil(np.abs(target - now).max() / (s.slider_rate * dt)))
                for j in range(1, steps + 1):
                    command.FixValue(ctx, now + (target - now) * j / steps)
                    runner.advance(simulator, diagram, ctx.get_time() + dt)
                now = np.array(target, float)
                runner.advance(simulator, diagram, ctx.get_time() + s.settle)
                last, held_from = look(), ctx.get_time()
                while True:  # held until the board stops moving in the image
                    runner.advance(simulator, diagram, ctx.get_time() + s.still_period)
                    rgb, stamp, found = view = look()
                    moved = _moved(last[2], found)
                    last = view
                    if moved is None or moved < s.still_px or ctx.get_time() - held_from > s.max_settle:
                        break
                record = {
                    "index": k,
                    "set_points": np.asarray(target, float).tolist(),
                    "sliders": diagram.GetOutputPort("robot.slider_status").Eval(ctx).tolist(),
                    "image_time": stamp,
                    "moved_px": moved,
                    "corners": 0 if found is None else len(found[0]),
                }
                if diagram.HasOutputPort("truth.X_WT"):
                    X = diagram.GetOutputPort("truth.X_WT").Eval(ctx)
                    record["X_WT_true"] = np.asarray(X.GetAsMatrix4(), float).tolist()
                if writer is not None:
                    t = ctx.get_time()
                    if rgb.size:  # none yet from a real camera
                        writer.frame(t, float(stamp), rgb, None, "camera0")
                        writer.json(flight_log.FRAME, t, {"image_time": float(stamp), "colour": True})
                    writer.json(VIEW, t, dict(record))
                records.append({**record, "rgb": rgb})
                if progress:
                    progress(f"pose {k + 1}/{len(set_points)}: {record['corners']} corners")
    return records


def _std(value: float) -> float | None:
    """A standard deviation for the JSON: None where the views do not determine the parameter."""
    return float(value) if np.isfinite(value) else None


def _moved(before, after) -> float | None:
    """The largest move [px] of a corner found in both of two views; None where there is none."""
    if before is None or after is None:
        return None
    earlier = {tuple(np.round(p, 6)): uv for uv, p in zip(*before, strict=True)}
    moves = [np.linalg.norm(uv - earlier[key]) for uv, p in zip(*after, strict=True)
             if (key := tuple(np.round(p, 6))) in earlier]  # fmt: skip
    return float(max(moves)) if moves else None


def records_from_log(path: str | Path) -> tuple[list[dict], str]:
    """A session log's view records (with their images) and its session's scenario (YAML)."""
    log = flight_log.reader.FlightLog(path)
    log.require([VIEW], "a robot calibration's refit")
    if log.run.get("experiment") != "calibrate_robot":
        raise flight_log.reader.LogError(
            f"{path}: a log of {log.run.get('experiment')!r}; allowed: a `ckm calibrate robot` session's"
        )
    images = dict(zip(log.log_times(flight_log.COLOUR), log.messages(flight_log.COLOUR), strict=True))
    records = []
    for record in log.json(VIEW):
        message = images.get(round(record["t"] * 1e9))  # none: the camera had no frame yet
        rgb = np.zeros((0, 0, 3), np.uint8) if message is None else flight_log.reader.decode_image(message)
        records.append({**record, "rgb": rgb})
    return records, log.attachments.get("scenario.yaml", b"").decode()


def views_of(records: list[dict], s: RobotCalibrationScenario) -> tuple[list[rc.BoardView], list[dict]]:
    """The views whose board shows at least ``min_corners`` corners, and a line on each record."""
    board = s.board.board()
    views, seen = [], []
    for record in records:
        found = board.detect(record["rgb"]) if record["rgb"].size else None
        corners = 0 if found is None else len(found[0])
        used = corners >= s.min_corners
        seen.append({"index": record["index"], "corners": corners, "used": used})
        if used:
            truth = record.get("X_WT_true")
            views.append(
                rc.BoardView(
                    f"pose{record['index']:03d}",
                    np.asarray(record["sliders"], float),
                    found[0],
                    found[1],
                    None if truth is None else np.asarray(truth, float),
                )
            )
    return views, seen


def calibrate(s: RobotCalibrationScenario, views: list[rc.BoardView]) -> dict:
    """Fits the views, holding out every ``1 / held_out``-th; returns the report (``parameters`` with
    ``initial``, ``fitted``, ``std``; ``tip_error_mm`` ``before`` and ``after`` on the held-out poses) and
    the fitted robot under ``robot``."""
    need = 8
    if len(views) < need:
        raise rc.RobotCalibrationError(
            f"the board was seen (>= {s.min_corners} corners) in {len(views)} views; at least {need} needed"
        )
    every = max(2, round(1.0 / s.held_out))
    held = [v for k, v in enumerate(views) if k % every == every - 1]
    used = [v for k, v in enumerate(views) if k % every != every - 1]
    camera = opencv_camera(s.camera)
    model = rc.Model(s.robot, camera, used, np.eye(4), X_TC(s.robot, s.camera))
    model.X_WB0 = rc.initial_board_pose(model, camera)
    # in stages, each from the last: far from the solution the joint fit finds other minima (the hand-eye
    # bent to explain the sag). "before" is the model as described, only the board's pose fitted.
    board = list(range(11, 17))
    board_only = rc.fit(model, board)
    before = rc.tip_errors(dataclasses.replace(board_only, robot=s.robot), held, camera)
    gravity = rc.fit(model, [0, 1, *board], board_only.x)
    full = rc.fit(model, list(range(len(rc.NAMES))), gravity.x)
    after = rc.tip_errors(full, held, camera)
    x0 = model.initial()
    parameters = {name: {"initial": float(x0[i]), "fitted": float(full.x[i]), "std": _std(full.std[i])}
                  for i, name in enumerate(rc.PHYSICAL)}  # fmt: skip
    for name, X0, X, k in (
        ("camera.X_TC", model.X_TC0, full.X_TC, 17),
        ("board.X_WB", model.X_WB0, full.X_WB, 11),
    ):
        std = full.std[k : k + 6]
        parameters[name] = {"initial": X0.tolist(), "fitted": X.tolist(), "std_xyz_m": std[:3].tolist(),
                            "std_rot_rad": std[3:].tolist()}  # fmt: skip

    def summary(e):
        return {"rms": float(np.sqrt(np.mean(e**2)) * 1000), "max": float(e.max() * 1000)}

    mount = full.X_TC @ np.linalg.inv(s.camera.X_PC().GetAsMatrix4())  # the tool mount, less the config's
    camera_mount = ToolMount(
        xyz=mount[:3, 3].tolist(),
        rpy_deg=np.degrees(RollPitchYaw(RotationMatrix(mount[:3, :3])).vector()).tolist(),
    )
    fitted = dataclasses.replace(full.robot, tools=dataclasses.replace(full.robot.tools, camera=camera_mount))
    return {
        "parameters": parameters,
        "tip_error_mm": {
            "before": summary(before),
            "after": summary(after),
            "against": "truth" if held[0].X_WT_true is not None else "camera",
        },  # fmt: skip
        "views": {"fitted": len(used), "held_out": len(held)},
        "undetermined": [n for i, n in enumerate(rc.PHYSICAL) if not np.isfinite(full.std[i])],
        "reprojection_rms_px": {"before": board_only.rms_px, "after": full.rms_px},
        "iterations": full.iterations,
        "robot": fitted,
    }
