"""What a plug trial draws from its seed, and where it starts: the tool frames, the nominal start solved
once per robot and socket (kept on disk, ``diagrams.solve_cache``), and its jittered copy."""

import dataclasses

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from ckm_drake.arc import UnreachableError
from ckm_drake.kinematics import Coordinates
from ckm_drake.limits import LimitError, Limits
from ckm_drake.resolved_rates import inverse_kinematics
from diagrams import solve_cache
from diagrams.experiments.detector.dataset import draw_look
from diagrams.experiments.plug.scenario import PlugScenario


@dataclasses.dataclass
class Trial:
    """What one trial draws from its seed."""

    task: str
    seed: int
    X_WR: RigidTransform
    look: object
    X_GH_held: RigidTransform
    q_start: np.ndarray


def X_TC(scenario: PlugScenario) -> RigidTransform:
    """The camera's optical frame on the tip (its tool mount, then the camera's own offset)."""
    return RigidTransform(scenario.robot.tools.X_TE("camera")) @ scenario.camera.X_PC()


def X_TG(scenario: PlugScenario) -> RigidTransform:
    return RigidTransform(scenario.robot.tools.X_TE("gripper"))


def target_offset(scenario: PlugScenario, task: str) -> float:
    """How far the tracking point is ahead of the jaws at the final pose [m] (see ``PlugTaskConfig``)."""
    half_depth = scenario.socket.plug_body[2] / 2
    return -half_depth if task == "unplug" else half_depth


_STARTS: dict = {}


def nominal_start(scenario: PlugScenario) -> tuple[np.ndarray, float]:
    """Bending coordinates with the jaws on the nominal socket's axis, square to the wall, as far in front of
    it as ``start_distance`` or, where the robot cannot reach that, the farthest centimetre short of it that
    it can (the camera, toed in, then sees the target near its image centre); returns (coordinates, that
    distance). Solved once per robot, socket and distance, and kept on disk (``diagrams.solve_cache``)."""
    key = repr((scenario.robot, scenario.socket_xyz, scenario.start_distance, scenario.camera.X_PC()))
    if key not in _STARTS and (stored := solve_cache.load("plug-start", key)) is not None:
        _STARTS[key] = (np.array(stored["q"]), float(stored["distance"]))
    if key not in _STARTS:
        X_WR = scenario.X_WR()
        z_R = X_WR.rotation().col(2)
        error = None
        for d in np.arange(scenario.start_distance, scenario.standoff + 0.02, -0.01):
            try:
                q = inverse_kinematics(
                    scenario.robot, X_WR.translation() + d * z_R, tool_axis_target=-z_R,
                    X_TE=X_TG(scenario).GetAsMatrix4(), tolerance=1e-4, restarts=8,
                )  # fmt: skip
                _STARTS[key] = (q, float(d))
                solve_cache.store("plug-start", key, {"q": q.tolist(), "distance": float(d)})
                break
            except UnreachableError as e:
                error = e
        else:
            raise ValueError(
                f"socket_xyz = {scenario.socket_xyz}: the jaws cannot reach a start on its axis between "
                f"start_distance and standoff + 0.02 m ({error})"
            )
    return _STARTS[key]


def solved_starts() -> dict:
    """The starts :func:`nominal_start` solved in this process, for a worker's :func:`adopt_starts`: the
    search takes seconds, in every worker again."""
    return dict(_STARTS)


def adopt_starts(starts: dict) -> None:
    _STARTS.update(starts)


def jittered_start(scenario: PlugScenario, jitter) -> np.ndarray:
    """The nominal start moved by ``jitter``, shortened (halved, up to four times) until it is inside the
    robot's limits: the nominal start leans on some of them."""
    limits = Limits(scenario.robot, Coordinates.BENDING)
    q0, _ = nominal_start(scenario)
    for scale in (1.0, 0.5, 0.25, 0.125, 0.0):
        q = q0 + scale * np.asarray(jitter)
        try:
            limits.validate(q)
            return q
        except LimitError:
            continue
    return q0


def draw_trial(scenario: PlugScenario, task: str, seed: int) -> Trial:
    rng = np.random.default_rng([seed, 0 if task == "unplug" else 1])
    X_WR = scenario.X_WR(rng)
    look = dataclasses.replace(draw_look(rng, "test"), layout="single")  # looks the detector never saw
    # Parallel jaws close along the grip frame's y: they centre the plug along it and square its flat sides
    # to their pads (no turn about x or z); it can sit off along x and z, and pivot about y between the pads.
    free = np.array([1.0, 0.0, 1.0])
    offset = rng.uniform(-1, 1, 3) * scenario.grasp_jitter * free
    turn = np.radians(rng.uniform(-1, 1, 3) * scenario.grasp_jitter_deg) * (1.0 - free)
    held = RigidTransform(RollPitchYaw(turn), offset) if task == "plugin" else RigidTransform()
    q = jittered_start(scenario, rng.uniform(-1, 1, 6) * scenario.start_jitter)
    return Trial(task, seed, X_WR, look, held, q)
