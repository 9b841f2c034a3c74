"""The eye-in-hand task's phases and servo law (paper section 3.4), as a pure step function.

Phases: settle (the robot reaches its start), detect (hold still, find the target, measure the wall's normal
from the depth image; turn left to look for it when nothing is seen), align (IBVS on the tracking point
with Z, eq. 28-30 for a point with its depth, turning the gripper's axis onto the wall's normal and,
plug-in, the blades onto the slots), stroke (along the socket's axis: servoed onto the axis while the
camera sees the target, then blind, as the blades hide the slots, with the servo's recent twist, or along
a straight line when it had none), grip (the valve closes, unplug, or opens, plug-in), retreat (back along
the axis), done. A missing detection holds still; one missing longer than ``lost_timeout`` ends the
trial, as does any phase longer than ``phase_timeout``.

Everything here is what the robot can know: the camera's measurement and the tip pose estimated from the
sliders. The twist is the camera's, in the camera frame; eq. 32-34 carry it to the base.
"""

import dataclasses
import enum

import numpy as np

from ckm_drake.servo import CameraIntrinsics
from ckm_drake.target_measurement import TargetMeasurement


class Phase(enum.IntEnum):
    SETTLE = 0
    DETECT = 1
    ALIGN = 2
    STROKE = 3
    GRIP = 4
    RETREAT = 5
    DONE = 6
    FAILED = 7


@dataclasses.dataclass(frozen=True)
class PlugTaskConfig:
    task: str
    """'unplug' or 'plugin'."""
    intrinsics: CameraIntrinsics
    X_CG: np.ndarray
    """The gripper frame in the camera frame (4 x 4; both mounts are tool data)."""
    target_offset: float
    """Where the tracking point is ahead of the gripper (along its +z) at the final pose [m]: the plug's back
    face (unplug, negative) or the socket's face (plug-in)."""
    R_GR: np.ndarray
    """The receptacle's orientation in the gripper frame when the blades are aligned (plug-in's roll)."""
    standoff: float
    stroke: float
    """Length of the final stroke [m]."""
    retreat: float
    stroke_speed: float
    align_tolerance_px: float
    align_frames: int
    gain: float
    angular_gain: float
    max_speed: float
    settle: float
    grip_wait: float
    phase_timeout: float
    lost_timeout: float
    detect_frames: int = 5
    align_tolerance_z: float = 2e-3
    align_tolerance_angle: float = np.radians(1.0)
    frame_age: float = 0.1
    """A measurement older than this is not used [s]."""
    stroke_gain: float = 4.0
    """IBVS gain while the stroke closes in [1/s]: its goal moves, and a slower loop lags it."""
    blind_standoff: float = 0.003
    """Closer than this the blades hide the slots: the stroke's last part goes on blind [m]."""
    blind_frames: float = 10.0
    """The blind part of the stroke goes on at the servo's velocity averaged over about this many frames
    (an exponential average): it keeps the lateral correction the camera found necessary, which the
    socket's axis in the slider estimate drops (the estimate's Jacobian is off by the sag's few per cent)."""
    approach_speed: float = 0.0
    """The stroke's speed until the plan is ``slow_standoff`` before the final pose [m/s], servoed on the
    camera; 0: ``stroke_speed`` all the way."""
    slow_standoff: float = 0.04
    """Where the stroke slows to ``stroke_speed`` [m]: before the blades meet the receptacle's face, or
    the jaws the plug."""
    press_speed: float = 0.0
    """The stroke's speed past the plan's full insertion (its first ``standoff``: plug-in's press) [m/s];
    0: ``stroke_speed``. The blind press goes this many times as fast as the stroke, its lateral
    correction too (the camera found it per unit of travel)."""
    retreat_speed: float = 0.0
    """Speed of the retreat [m/s]; 0: twice ``stroke_speed``."""
    line_gain: float = 3.0
    """Gain pulling the stroke and the retreat back onto their straight line [1/s]."""
    search_after: float = 0.5
    """Detect: nothing seen this long after the phase began, the camera turns to its left (about its y
    axis) to look for the target, ..."""
    search_rate: float = 0.15
    """... at this rate [rad/s], ..."""
    search_angle: float = np.radians(12.0)
    """... at most this far [rad]: plug-in's held plug hides the left of the image, where a socket off to
    that side sits. The lost-detection timeout runs after the search."""


@dataclasses.dataclass(frozen=True)
class TaskState:
    phase: Phase = Phase.SETTLE
    since: float = 0.0
    """When the phase began [s]."""
    valve: float = 0.0
    normal_W: tuple = ()  # noqa: N815 - monogram notation
    """The wall's normal in W (towards the robot), averaged over the frames that had one."""
    normals: int = 0
    good_frames: int = 0
    """Of the align's ``recent_errors``, how many were within the tolerances."""
    recent_errors: tuple = ()
    """(time, *errors) of the align's last readings, each counted once (see ``error``): ``align_frames``
    and a quarter more."""
    last_seen: float = -np.inf
    reason: str = ""
    error: tuple = (np.nan,) * 5
    """The align errors of the last measurement used: [du px, dv px, dZ m, axis rad, roll rad]."""
    X_WC0: tuple = ()  # noqa: N815 - monogram notation
    """The camera's estimated pose (4 x 4, flattened) where the straight line of the stroke (from its last
    visual correction) or of the retreat starts, ..."""
    line_since: float = 0.0
    """... and when [s]."""
    stroke_twist: tuple = ()
    """The stroke's servo twist (camera frame), averaged over about ``blind_frames`` frames."""
    stroke_start: tuple = ()
    """(Z, the estimate's camera position along the axis) at the stroke's first measured frame, ..."""
    approach_ratio: float = 1.0
    """... and from them the camera's true approach (its Z's fall) over the estimate's, once the estimate
    has moved 5 mm: the blind part of the stroke moves the estimate at ``stroke_speed`` over this, so that
    the jaws end where the plan says (probed: the estimate's Jacobian along the axis is off by about 20 %,
    and 9 cm of blind stroke overshot the grasp by 8 mm)."""


def initial_state(config: PlugTaskConfig) -> TaskState:
    return TaskState(valve=1.0 if config.task == "plugin" else 0.0)


def desired_features(config: PlugTaskConfig, standoff: float) -> tuple[np.ndarray, float]:
    """The tracking point's goal pixel and depth with the gripper ``standoff`` before its final pose."""
    p_G = np.array([0.0, 0.0, config.target_offset + standoff, 1.0])
    p_C = (config.X_CG @ p_G)[:3]
    return config.intrinsics.project(p_C), float(p_C[2])


def _wrap(angle: float) -> float:
    return float((angle + np.pi / 2) % np.pi - np.pi / 2)  # the slots' line has no direction: modulo pi


def align_twist(config: PlugTaskConfig, m: TargetMeasurement, R_WC: np.ndarray, normal_W: np.ndarray,
                standoff: float | None = None, approach_speed: float = 0.0):  # fmt: skip
    """The camera twist [v; omega] (camera frame) that brings the jaws onto the socket's axis ``standoff``
    before their final pose (default: the align phase's), and its errors (du, dv, dZ, axis angle, roll).
    ``approach_speed`` [m/s]: the standoff closes at this speed (the stroke's, while the camera still sees
    the target), and the goal's rates are fed forward (ds*/dt of eq. 28)."""
    intr = config.intrinsics
    standoff = config.standoff if standoff is None else standoff
    s_goal, z_goal = desired_features(config, standoff)
    s_next, z_next = desired_features(config, standoff - approach_speed * 0.01)
    rate = (np.array([*(s_next - s_goal) / [intr.fx, intr.fy], z_next - z_goal])) / 0.01
    a = config.X_CG[:3, 2]  # the gripper's axis in the camera frame
    goal = R_WC.T @ -normal_W  # into the wall
    omega = config.angular_gain * np.cross(a, goal)
    axis_error = float(np.arctan2(np.linalg.norm(np.cross(a, goal)), a @ goal))
    roll_error = 0.0
    if config.task == "plugin" and np.isfinite(m.roll):
        x_R = config.X_CG[:3, :3] @ config.R_GR[:, 0]
        roll_error = _wrap(m.roll - np.arctan2(x_R[1], x_R[0]))
        omega = omega + config.angular_gain * roll_error * a
    x, y = (m.pixel[0] - intr.cx) / intr.fx, (m.pixel[1] - intr.cy) / intr.fy
    xs, ys = (s_goal[0] - intr.cx) / intr.fx, (s_goal[1] - intr.cy) / intr.fy
    Z, lam = m.depth, (config.stroke_gain if approach_speed else config.gain)
    xd, yd, zd = -lam * (x - xs) + rate[0], -lam * (y - ys) + rate[1], -lam * (Z - z_goal) + rate[2]
    wx, wy, wz = omega
    vz = -zd - y * Z * wx + x * Z * wy
    vx = Z * (x * vz / Z + x * y * wx - (1 + x * x) * wy + y * wz - xd)
    vy = Z * (y * vz / Z + (1 + y * y) * wx - x * y * wy - x * wz - yd)
    v = np.array([vx, vy, vz])
    speed = np.linalg.norm(v)
    if speed > config.max_speed:
        v *= config.max_speed / speed
    errors = (m.pixel[0] - s_goal[0], m.pixel[1] - s_goal[1], Z - z_goal, axis_error, roll_error)
    return np.concatenate([v, omega]), errors


def _approach(config: PlugTaskConfig) -> tuple[float, float, float]:
    """(the stroke's first speed [m/s], how long it goes at it [s], the standoff where it ends [m]): at
    ``approach_speed`` to ``slow_standoff``, where the stroke starts farther and has one."""
    if not config.approach_speed or config.standoff <= config.slow_standoff:
        return config.stroke_speed, 0.0, config.standoff
    fast = (config.standoff - config.slow_standoff) / config.approach_speed
    return config.approach_speed, fast, config.slow_standoff


def _press(config: PlugTaskConfig) -> tuple[float, float]:
    """(the press's speed [m/s], when in the stroke it begins [s]: where the plan is fully in)."""
    _, fast, slowing = _approach(config)
    return config.press_speed or config.stroke_speed, fast + slowing / config.stroke_speed


def stroke_standoff(config: PlugTaskConfig, elapsed: float) -> tuple[float, float]:
    """(how far before its final pose the stroke's plan has the gripper [m], how fast that closes [m/s])
    ``elapsed`` s into the stroke: from ``standoff`` at ``approach_speed`` to ``slow_standoff``, then at
    ``stroke_speed`` to 0 (fully in), then at ``press_speed`` (negative: the press)."""
    approach, fast, slowing = _approach(config)
    press, begins = _press(config)
    if elapsed < fast:
        return config.standoff - approach * elapsed, approach
    if press == config.stroke_speed or elapsed <= begins:
        return slowing - config.stroke_speed * (elapsed - fast), config.stroke_speed
    return -press * (elapsed - begins), press


def camera_needed(config: PlugTaskConfig, state: TaskState, t: float) -> bool:
    """Whether ``step`` may use a frame taken at ``t``: in detect and align, and in the stroke while it is
    servoed (``standoff`` > ``blind_standoff``). Settling, blind, gripping and retreating, no frame is
    used, so none need be taken (rendered, detected, tracked)."""
    if state.phase is Phase.STROKE:
        return stroke_standoff(config, t - state.since)[0] > config.blind_standoff
    return state.phase in (Phase.DETECT, Phase.ALIGN)


def step(config: PlugTaskConfig, state: TaskState, t: float, m: TargetMeasurement, X_WC: np.ndarray):
    """One servo period: returns (the new state, the camera twist [v; omega] in the camera frame)."""
    still = np.zeros(6)
    elapsed = t - state.since
    fresh = m.valid and t - m.time <= config.frame_age
    seen = m.time if fresh else state.last_seen
    R_WC = X_WC[:3, :3]

    def go(phase: Phase, **changes) -> TaskState:
        return dataclasses.replace(
            state, phase=phase, since=t, good_frames=0, recent_errors=(), last_seen=seen, **changes
        )

    if state.phase in (Phase.DONE, Phase.FAILED):
        return state, still
    if state.phase is not Phase.SETTLE and elapsed > config.phase_timeout:
        return go(Phase.FAILED, reason=f"timeout ({state.phase.name.lower()})"), still
    searching = state.phase in (Phase.DETECT, Phase.ALIGN)
    search_time = config.search_angle / config.search_rate if state.phase is Phase.DETECT else 0.0
    waited = t - max(seen, state.since)
    if searching and waited > config.lost_timeout + (search_time if seen < state.since else 0.0):
        return go(Phase.FAILED, reason="lost detection"), still
    state = dataclasses.replace(state, last_seen=seen)
    if state.phase is Phase.SETTLE:
        return (go(Phase.DETECT) if t >= config.settle else state), still
    if state.phase is Phase.DETECT:
        if (
            not fresh
            and seen < state.since
            and config.search_after < elapsed < config.search_after + search_time
        ):
            return state, np.array([0.0, 0.0, 0.0, 0.0, -config.search_rate, 0.0])  # never seen: look left
        if fresh and np.all(np.isfinite(m.normal)):
            n = R_WC @ m.normal
            total = (np.array(state.normal_W) * state.normals if state.normals else 0) + n
            state = dataclasses.replace(
                state, normal_W=tuple(total / (state.normals + 1)), normals=state.normals + 1
            )
            if state.normals >= config.detect_frames:
                n = np.array(state.normal_W)
                return go(Phase.ALIGN, normal_W=tuple(n / np.linalg.norm(n))), still
        return state, still
    if state.phase is Phase.ALIGN:
        if not fresh:  # no new evidence either way: hold still, and the count, until it is seen again
            return state, still
        normal = np.array(state.normal_W)
        if np.all(np.isfinite(m.normal)):  # still far enough for depth: refine the wall's normal
            normal = 0.8 * normal + 0.2 * (R_WC @ m.normal)
            normal /= np.linalg.norm(normal)
        twist, e = align_twist(config, m, R_WC, normal)
        # aligned when align_frames of the last readings (a quarter more) are within the tolerances, the
        # newest too: a reading at the tolerance's edge that flickers out now and then restarts nothing
        recent = state.recent_errors
        if not recent or recent[-1][0] != m.time:  # a reading counts once, however often it is used
            recent = (*recent, (m.time, *e))[-(config.align_frames + max(1, config.align_frames // 4)) :]
        within = [_within(config, r[1:]) for r in recent]
        state = dataclasses.replace(
            state, normal_W=tuple(normal), good_frames=sum(within), recent_errors=recent, error=tuple(e)
        )
        if within[-1] and sum(within) >= config.align_frames:
            return go(Phase.STROKE, X_WC0=tuple(X_WC.ravel()), line_since=t), still
        return state, twist
    axis_W = -np.array(state.normal_W)  # into the wall
    if state.phase is Phase.STROKE:
        standoff, closing = stroke_standoff(config, elapsed)
        if standoff <= config.standoff - config.stroke:
            return go(Phase.GRIP, valve=1.0 - state.valve), still
        if fresh and m.found and standoff > config.blind_standoff:  # its features seen: servo on them
            twist, e = align_twist(config, m, R_WC, -axis_W, standoff, closing)
            mean = twist
            if state.stroke_twist:
                mean = np.array(state.stroke_twist) + (twist - state.stroke_twist) / config.blind_frames
            along = float(X_WC[:3, 3] @ axis_W)
            start, ratio = state.stroke_start, state.approach_ratio
            if np.isfinite(m.depth):
                start = start or (m.depth, along)  # the first frame with a depth
                if along - start[1] > 5e-3:
                    ratio = float(
                        np.clip((start[0] - m.depth) / config.X_CG[2, 2] / (along - start[1]), 0.5, 2.0)
                    )
            state = dataclasses.replace(
                state, X_WC0=tuple(X_WC.ravel()), line_since=t, error=tuple(e), stroke_twist=tuple(mean),
                stroke_start=start, approach_ratio=ratio,
            )  # fmt: skip
            return state, twist
        v_W = axis_W * config.stroke_speed
        if state.stroke_twist:  # blind after a servoed part: on as the camera last had to go, ...
            v_W = np.asarray(state.X_WC0, float).reshape(4, 4)[:3, :3] @ np.array(state.stroke_twist)[:3]
            # ... along the axis at the speed that is the plan's in truth (the press too: its length is
            # the lead over the tip that pushes, measured in truth)
            v_W = v_W + (config.stroke_speed / state.approach_ratio - v_W @ axis_W) * axis_W
        press, begins = _press(config)
        pressing_since = state.since + begins
        if press != config.stroke_speed and t > pressing_since:  # the press, at its own speed
            if state.line_since < pressing_since:  # the line goes on from where its plan is at the switch
                X0 = np.asarray(state.X_WC0, float).reshape(4, 4).copy()
                X0[:3, 3] += v_W * (pressing_since - state.line_since)
                state = dataclasses.replace(state, X_WC0=tuple(X0.ravel()), line_since=pressing_since)
            v_W = v_W * (press / config.stroke_speed)
            # pressed against the receptacle, a slider-based estimate leaves the line by the push itself:
            # pulling it back would push the blades across their slots
            return state, line_twist(dataclasses.replace(config, line_gain=0.0), state, X_WC, v_W,
                                     t - state.line_since)  # fmt: skip
        return state, line_twist(config, state, X_WC, v_W, t - state.line_since)
    if state.phase is Phase.GRIP:
        if elapsed < config.grip_wait:
            return state, still
        return go(Phase.RETREAT, X_WC0=tuple(X_WC.ravel()), line_since=t), still
    # RETREAT
    speed = config.retreat_speed or 2 * config.stroke_speed
    if elapsed >= config.retreat / speed:
        return go(Phase.DONE), still
    return state, line_twist(config, state, X_WC, -speed * axis_W, t - state.line_since)


def _within(config: PlugTaskConfig, e) -> bool:
    """Whether align errors ``e`` ([du px, dv px, dZ m, axis rad, roll rad]) are within the tolerances."""
    return bool(
        np.hypot(e[0], e[1]) < config.align_tolerance_px
        and abs(e[2]) < config.align_tolerance_z
        and e[3] < config.align_tolerance_angle
        and abs(e[4]) < config.align_tolerance_angle
    )


def line_twist(config: PlugTaskConfig, state: TaskState, X_WC, velocity_W, elapsed: float):
    """The camera twist (camera frame) along the straight line from ``state.X_WC0`` at ``velocity_W``,
    with the estimate's drift off the line (and off the start's orientation) pulled back: integrated
    rates drift, and a millimetre across the slots is a jam."""
    X0 = np.asarray(state.X_WC0, float).reshape(4, 4)
    p_goal = X0[:3, 3] + velocity_W * elapsed
    v_W = velocity_W + config.line_gain * (p_goal - X_WC[:3, 3])
    R_err = X0[:3, :3] @ X_WC[:3, :3].T  # rotation from the present orientation to the start's
    angle = np.arccos(np.clip((np.trace(R_err) - 1) / 2, -1.0, 1.0))
    w = np.array([R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0], R_err[1, 0] - R_err[0, 1]])
    omega_W = config.line_gain * (angle / (2 * np.sin(angle)) * w if angle > 1e-9 else w / 2)
    R_CW = X_WC[:3, :3].T
    return np.concatenate([R_CW @ v_W, R_CW @ omega_W])
