"""The eye-in-hand task: the align servo converges on a moving camera, the phases run in order, a lost
detection and a timeout end a trial, and the wall's normal and depth are measured from a depth image."""

import dataclasses

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from ckm_drake.plug_task import (
    Phase,
    PlugTaskConfig,
    align_twist,
    camera_needed,
    desired_features,
    initial_state,
    step,
    stroke_standoff,
)
from ckm_drake.servo import CameraIntrinsics
from ckm_drake.target_measurement import TargetMeasurement, box_depth, plane_depth, wall_normal, wall_plane

INTR = CameraIntrinsics()
X_TC = RigidTransform(RollPitchYaw(np.radians([0.0, -10.0, 0.0])), [0.035, 0.0, 0.025])
X_TG = RigidTransform([0.0, 0.0, 0.06])


def config(task="plugin", **changes) -> PlugTaskConfig:
    values = dict(
        task=task, intrinsics=INTR, X_CG=(X_TC.inverse() @ X_TG).GetAsMatrix4(),
        target_offset=0.013 if task == "plugin" else -0.013, R_GR=np.eye(3), standoff=0.07, stroke=0.076,
        retreat=0.06, stroke_speed=0.01, align_tolerance_px=1.0, align_frames=5, gain=2.0, angular_gain=2.0,
        max_speed=0.05, settle=0.5, grip_wait=0.4, phase_timeout=20.0, lost_timeout=1.0,
    )  # fmt: skip
    values.update(changes)
    return PlugTaskConfig(**values)


def twist_exp(X: RigidTransform, V_C, dt: float) -> RigidTransform:
    """Moves a frame by the twist [v; omega] given in its own frame for dt."""
    w = np.asarray(V_C[3:]) * dt
    angle = np.linalg.norm(w)
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RotationMatrix

    R = RotationMatrix(AngleAxis(angle, w / angle)) if angle > 0 else RotationMatrix()
    return X @ RigidTransform(R, np.asarray(V_C[:3]) * dt)


def measure(X_WC: RigidTransform, X_WR: RigidTransform, t: float) -> TargetMeasurement:
    """A perfect camera: the receptacle frame's origin, its depth, its x axis's angle, the wall's normal."""
    X_CR = X_WC.inverse() @ X_WR
    p = X_CR.translation()
    x_axis = X_CR.rotation().col(0)
    tip = INTR.project(p + 0.01 * x_axis)
    pixel = INTR.project(p)
    return TargetMeasurement(
        valid=True, time=t, pixel=pixel, depth=float(p[2]), roll=float(np.arctan2(*(tip - pixel)[::-1])),
        normal=X_CR.rotation().col(2), score=0.9,
    )  # fmt: skip


def test_the_goal_puts_the_target_on_the_jaws_axis_at_the_standoff():
    c = config()
    pixel, z = desired_features(c, 0.05)
    p_C = np.array([*(INTR.centred(pixel) / [INTR.fx, INTR.fy]), 1.0]) * z
    p_G = (np.linalg.inv(c.X_CG) @ [*p_C, 1.0])[:3]
    assert p_G == pytest.approx([0.0, 0.0, c.target_offset + 0.05], abs=1e-9)


@pytest.mark.parametrize("task", ["plugin", "unplug"])
def test_the_align_servo_brings_the_jaws_onto_the_socket_axis(task):
    """A camera moved exactly by the commanded twist from 3 cm off, turned 6 degrees: the jaws end on the
    socket's axis at the standoff, square to the wall (and, plug-in, the blades along the slots)."""
    c = config(task)
    X_WR = RigidTransform(RollPitchYaw(np.radians([180.0, 0, 0])), [0.0, 0.0, 0.0])  # facing +z... towards -z
    X_WR = RigidTransform(
        RollPitchYaw(np.radians([0.0, 180.0, 0.0])), [0.0, 0.0, 0.3]
    )  # R's +z towards W's -z
    X_WG_goal = X_WR @ RigidTransform(
        RollPitchYaw(np.radians([0.0, 180.0, 0.0])), [0, 0, c.target_offset + c.standoff]
    )
    X_WC = (
        X_WG_goal
        @ RigidTransform(RollPitchYaw(np.radians([4.0, -3.0, 3.0])), [0.02, -0.02, -0.01])
        @ X_TG.inverse()
        @ X_TC
    )
    normal_W = X_WR.rotation().col(2)
    for k in range(600):
        m = measure(X_WC, X_WR, k / 30)
        V, errors = align_twist(c, m, X_WC.rotation().matrix(), normal_W)
        X_WC = twist_exp(X_WC, V, 1 / 30)
    X_WG = X_WC @ X_TC.inverse() @ X_TG
    assert np.hypot(errors[0], errors[1]) < 0.05 and abs(errors[2]) < 1e-4
    axis = X_WG.rotation().col(2)
    assert axis @ -normal_W == pytest.approx(1.0, abs=1e-6)
    p_R = (X_WR.inverse() @ X_WG).translation()
    assert p_R[:2] == pytest.approx([0, 0], abs=1e-4)  # on the axis
    assert p_R[2] == pytest.approx(c.target_offset + c.standoff, abs=1e-4)
    if task == "plugin":
        assert abs(errors[4]) < 1e-3  # the slots' line where the blades want it


def run_phases(c: PlugTaskConfig, seen, seconds: float = 40.0, kick=None, drift=(0.0, 0.0, 0.0), alter=None,
               scale: float = 1.0, shear=None):  # fmt: skip
    """Steps the task at 30 Hz, the camera moved by the commanded twist (``seen(t)``: whether the target is
    detected; ``kick``: (time [s], shift [m]): the camera shoved sideways then, as a drift of the robot
    would; ``drift`` [m/s, W]: the real camera moves this much faster than the estimate the task is given
    says, as a robot whose Jacobian is off does); returns the phases visited with their start times, the
    final state and the jaws' position in the receptacle's frame when the grip began. ``alter(state, m)``:
    the measurement the task gets instead of the perfect one; ``scale``: the real camera moves this many
    times as far as the estimate says (a Jacobian off by a factor); ``shear`` (3 x 3): the real camera is
    off by this times the estimate's position besides (a Jacobian that turns part of a motion sideways)."""
    X_WR = RigidTransform(RollPitchYaw(np.radians([0.0, 180.0, 0.0])), [0.0, 0.0, 0.3])
    X_WC = RigidTransform()  # the estimate
    X_CG = RigidTransform(c.X_CG)
    state, visited, p_RG = initial_state(c), [], None
    for k in range(int(seconds * 30)):
        t = k / 30
        p_real = scale * X_WC.translation()
        if shear is not None:
            p_real = p_real + np.asarray(shear) @ X_WC.translation()
        X_real = RigidTransform(np.asarray(drift) * t) @ RigidTransform(X_WC.rotation(), p_real)
        m = measure(X_real, X_WR, t) if seen(t) else TargetMeasurement(time=t)
        m = alter(state, m) if alter is not None else m
        state, V = step(c, state, t, m, X_WC.GetAsMatrix4())
        if not visited or visited[-1][0] is not state.phase:
            visited.append((state.phase, t))
            if state.phase is Phase.GRIP:
                p_RG = (X_WR.inverse() @ X_real @ X_CG).translation()
        if kick is not None and abs(t - kick[0]) < 1e-9:
            X_WC = RigidTransform(kick[1]) @ X_WC
        X_WC = twist_exp(X_WC, V, 1 / 30)
    return visited, state, p_RG


def test_the_stroke_does_not_follow_a_box_without_the_targets_features():
    """Unplug: below the depth's range the plug's face is not found and the tracker falls back on the YOLO
    box (probed: 55-140 px off its face close up); servoing on it pulled the jaws 16 mm off the axis. A
    measurement without the target's features (``found`` false) sends the stroke on blind."""
    import dataclasses

    c = config("unplug", stroke=0.07)

    def box_only_in_the_stroke(state, m):
        if state.phase is not Phase.STROKE or not m.valid:
            return m
        return dataclasses.replace(m, pixel=m.pixel + [60.0, -40.0], roll=np.nan, depth_source="wall")

    assert not dataclasses.replace(measure(RigidTransform(), RigidTransform([0, 0, 0.3]), 0.0),
                                   roll=np.nan, depth_source="wall").found  # fmt: skip
    _, state, p_RG = run_phases(c, lambda t: True, alter=box_only_in_the_stroke)
    assert state.phase is Phase.DONE and np.hypot(*p_RG[:2]) < 1e-3


@pytest.mark.parametrize("retreat_speed", [0.0, 0.05])
def test_the_phases_run_in_order_and_the_stroke_ends_on_the_axis(retreat_speed):
    c = config("unplug", stroke=0.07, retreat_speed=retreat_speed)
    visited, state, p_RG = run_phases(c, lambda t: True)
    phases = [p for p, _ in visited]
    assert phases == [
        Phase.SETTLE,
        Phase.DETECT,
        Phase.ALIGN,
        Phase.STROKE,
        Phase.GRIP,
        Phase.RETREAT,
        Phase.DONE,
    ]
    times = dict(visited)
    assert times[Phase.DETECT] == pytest.approx(c.settle, abs=1 / 30)
    assert times[Phase.GRIP] - times[Phase.STROKE] == pytest.approx(c.stroke / c.stroke_speed, abs=1 / 15)
    assert times[Phase.DONE] - times[Phase.RETREAT] == pytest.approx(
        c.retreat / (retreat_speed or 2 * c.stroke_speed), abs=1 / 15
    )
    assert state.valve == 1.0  # unplug: the jaws closed once, at the end of the stroke
    # The jaws on the socket's axis at their final pose: the target (here R's origin) target_offset ahead.
    assert np.hypot(*p_RG[:2]) < 1e-4
    assert p_RG[2] == pytest.approx(c.standoff - c.stroke + c.target_offset, abs=5e-4)


@pytest.mark.parametrize("task", ["unplug", "plugin"])
def test_a_faster_approach_slows_before_contact_and_ends_the_stroke_on_the_axis(task):
    """At an ``approach_speed`` of 3 cm/s to ``slow_standoff`` (2.5 cm), then the stroke's 1 cm/s: the
    plan's standoff is continuous and falls at those speeds (and at the press's past 0), the camera is
    wanted through the fast part, the stroke takes 4.5 cm / 3 cm/s + 2.5 cm / 1 cm/s (plus the press's
    length over its speed), and the jaws end on the axis at their final pose, as at one pace."""
    press = 0.03 if task == "plugin" else 0.0
    c = config(task, stroke=0.07 + press, approach_speed=0.03, slow_standoff=0.025, press_speed=0.02)
    t = np.linspace(0.0, 5.0, 5001)
    plan = np.array([stroke_standoff(c, x) for x in t])
    assert np.abs(np.diff(plan[:, 0])).max() < 0.03 * 1e-3 + 1e-12  # continuous: at most 3 cm/s x 1 ms
    assert plan[0].tolist() == [0.07, 0.03] and plan[1400, 1] == 0.03 and plan[1600, 1] == 0.01
    assert plan[1500, 0] == pytest.approx(0.025) and plan[4000, 0] == pytest.approx(0.0)
    assert plan[4500] == pytest.approx([-0.01, 0.02])
    state = dataclasses.replace(initial_state(c), phase=Phase.STROKE, since=0.0)
    assert all(camera_needed(c, state, x) for x in t[t < 3.7])
    visited, state, p_RG = run_phases(c, lambda t: True)
    assert state.phase is Phase.DONE
    times = dict(visited)
    expected = 0.045 / 0.03 + 0.025 / 0.01 + press / 0.02
    assert times[Phase.GRIP] - times[Phase.STROKE] == pytest.approx(expected, abs=1 / 15)
    assert np.hypot(*p_RG[:2]) < 1e-4
    assert p_RG[2] == pytest.approx(c.standoff - c.stroke + c.target_offset, abs=1e-3)  # a frame at 2 cm/s


def test_a_blind_stroke_pulls_a_drift_back_onto_its_line():
    """Aligned, then seen only in the stroke's first second: a 2.2 mm shove in the blind part is undone."""
    c = config("plugin", align_frames=10)
    seen_until = []

    def seen(t):
        return not seen_until or t < seen_until[0]

    visited, state, _ = run_phases(c, lambda t: True, seconds=8.0)
    stroke_start = dict(visited)[Phase.STROKE]
    seen_until.append(stroke_start + 1.0)
    _, _, p_blind = run_phases(c, seen, kick=(round((stroke_start + 3.0) * 30) / 30, [0.002, -0.001, 0.0]))
    _, _, p_seen = run_phases(c, lambda t: True)
    assert np.hypot(*p_seen[:2]) < 1e-4
    assert np.hypot(*(p_blind[:2] - p_seen[:2])) < 2e-4  # back on the line within 0.2 mm


def test_the_blind_stroke_keeps_the_correction_the_camera_needed():
    """The real camera drifts 0.5 mm/s sideways of what the estimate says; the target is unseen for the
    stroke's last 2 s (the blades hide the slots). On the estimate's line that would be 1 mm off at the
    grip; going on at the servo's averaged velocity, the jaws end within 0.1 mm of where a stroke seen to
    the end ends."""
    c = config("plugin", align_frames=10)
    drift = (0.5e-3, -0.2e-3, 0.0)
    visited, _, p_seen = run_phases(c, lambda t: True, drift=drift)
    times = dict(visited)
    blind_from = times[Phase.GRIP] - 2.0
    _, state, p_blind = run_phases(c, lambda t: t < blind_from, drift=drift)
    assert state.phase is Phase.DONE
    assert np.hypot(*p_seen[:2]) < np.linalg.norm(drift) / c.stroke_gain + 1e-5  # a P servo's lag, 0.13 mm
    assert np.hypot(*(p_blind[:2] - p_seen[:2])) < 1e-4


def test_a_lost_detection_holds_then_ends_the_trial():
    c = config("plugin", align_tolerance_px=1e-6)  # never aligned
    visited, state, _ = run_phases(c, lambda t: t < 3.0 or 3.5 < t < 5.0)
    assert state.phase is Phase.FAILED and state.reason == "lost detection"
    assert dict(visited)[Phase.FAILED] == pytest.approx(
        5.0 + c.lost_timeout, abs=2 / 30
    )  # 0.5 s gap survived


def test_a_phase_that_never_ends_times_out():
    c = config("plugin", align_tolerance_px=1e-6, phase_timeout=4.0)
    _, state, _ = run_phases(c, lambda t: True, seconds=10.0)
    assert state.phase is Phase.FAILED and state.reason == "timeout (align)"


def test_the_wall_normal_and_depth_come_from_a_tilted_plane():
    n_true = RollPitchYaw(np.radians([8.0, -5.0, 0.0])).ToRotationMatrix().col(2)
    n_true = -n_true if n_true[2] > 0 else n_true  # towards the camera
    v, u = np.mgrid[0:480, 0:640]
    rays = np.stack([(u - INTR.cx) / INTR.fx, (v - INTR.cy) / INTR.fy, np.ones_like(u, float)], -1)
    p0 = np.array([0.01, -0.02, 0.25])
    z = (p0 @ n_true) / (rays @ n_true)  # where each pixel's ray meets the plane
    rng = np.random.default_rng(0)
    depth = (z + rng.normal(0, 2e-4, z.shape)).astype(np.float32)
    box = (280, 200, 360, 280)
    normal = wall_normal(depth, INTR, box)
    assert np.degrees(np.arccos(normal @ n_true)) < 0.3
    assert box_depth(depth, box) == pytest.approx(z[240, 320], abs=1e-3)
    n, point = wall_plane(depth, INTR, box)
    assert plane_depth(n, point, INTR, (320.0, 240.0)) == pytest.approx(z[240, 320], abs=2e-4)
    depth[:] = 0  # nothing in range
    assert np.isnan(wall_normal(depth, INTR, box)).all() and np.isnan(box_depth(depth, box))


def test_the_wall_normal_is_the_plate_s_not_a_mix_of_plate_and_wall():
    """A wall 0.17 m away turned 4 degrees, with a wall plate raised 6.5 mm that fills the ring around the
    box only towards its upper left (the box is off the plate's centre): the normal stays within 0.3
    degrees (a least-squares fit of the whole ring, 3-sigma pruned, tilted by 2-3 degrees in the scene)."""
    n_true = RollPitchYaw(np.radians([0.0, 4.0, 0.0])).ToRotationMatrix().col(2)
    n_true = -n_true if n_true[2] > 0 else n_true
    v, u = np.mgrid[0:480, 0:640]
    rays = np.stack([(u - INTR.cx) / INTR.fx, (v - INTR.cy) / INTR.fy, np.ones_like(u, float)], -1)
    wall = (np.array([0.0, 0.0, 0.17]) @ n_true) / (rays @ n_true)
    plate = (np.array([0.0, 0.0, 0.17 - 0.0065]) @ n_true) / (rays @ n_true)
    box = (260, 180, 380, 300)
    on_plate = (u >= 170) & (u < 420) & (v >= 100) & (v < 330)  # the ring reaches 188-452 x 108-372
    z = np.where(on_plate, plate, wall)
    depth = (np.round(z / 1e-3) * 1e-3).astype(np.float32)  # the D435i's 1 mm steps
    n, point = wall_plane(depth, INTR, box)
    assert np.degrees(np.arccos(n @ n_true)) < 0.3
    assert plane_depth(n, point, INTR, (320.0, 240.0)) == pytest.approx(plate[240, 320], abs=1e-3)


def test_a_plug_is_tracked_by_its_back_face_not_its_cable():
    """A wall plate 0.16 m away, a plug's 32 x 22 mm back face 30 mm proud of it, and a cable stub coming
    out of the face towards the camera (a half cylinder, nearer still) that hides part of the face: the
    tracking point is the face's centre within 1.5 px, its Z within 1 mm."""
    from ckm_drake.target_measurement import plug_face

    v, u = np.mgrid[0:480, 0:640]
    z_face = 0.13
    depth = np.full((480, 640), 0.16)
    face_px = INTR.fx * np.array([0.032, 0.022]) / z_face
    centre = np.array([300.0, 250.0])
    on_face = (np.abs(u - centre[0]) < face_px[0] / 2) & (np.abs(v - centre[1]) < face_px[1] / 2)
    depth[on_face] = z_face
    r = INTR.fx * 0.0035 / z_face  # the stub: 7 mm across, from the face's centre to the left and out
    stub = (u < centre[0] + r) & (u > centre[0] - 150) & (np.abs(v - centre[1]) < r)
    depth[stub] = (
        z_face
        - 0.004 * np.sqrt(np.clip(1 - ((v[stub] - centre[1]) / r) ** 2, 0, 1))
        - 0.02 * (centre[0] - u[stub]).clip(0) / 150
    )
    depth = (np.round(depth / 1e-3) * 1e-3).astype(np.float32)
    box = (
        centre[0] - 150,
        centre[1] - face_px[1] / 2,
        centre[0] + face_px[0] / 2,
        centre[1] + face_px[1] / 2,
    )
    n, point = wall_plane(depth, INTR, box)
    pixel, z, *_ = plug_face(depth, INTR, box, n, point)
    assert np.linalg.norm(pixel - centre) < 1.5
    assert z == pytest.approx(z_face, abs=1e-3)
    assert plug_face(depth, INTR, box, n, point, min_range=z_face - 2e-3) is None  # at the range's edge


def plug_frame(z_face: float, centre, min_range: float, face_rgb=(62, 54, 74), plate_rgb=(232, 222, 180)):
    """A synthetic frame of a plug seen square on: a cream wall plate 30 mm behind the plug's dark 32 x 22
    mm back face, its cable stub (black) from the face's centre out to the left, a shaded side to its right;
    colour and depth aligned, the depth 0 nearer than ``min_range``. Returns (rgb, depth, face box [px])."""
    v, u = np.mgrid[0:480, 0:640]
    half = INTR.fx * np.array([0.032, 0.022]) / z_face / 2
    cx, cy = centre
    face = (np.abs(u - cx) < half[0]) & (np.abs(v - cy) < half[1])
    side = (u >= cx + half[0]) & (u < cx + half[0] + 0.15 * half[0]) & (np.abs(v - cy) < half[1])
    r = INTR.fx * 0.0035 / z_face
    stub = (u < cx + r) & (u > cx - 3 * half[0]) & (np.abs(v - cy) < r)
    rgb = np.empty((480, 640, 3), np.uint8)
    rgb[:] = plate_rgb
    rgb[side] = (22, 20, 24)
    rgb[face] = face_rgb
    rgb[stub] = (12, 12, 12)
    rgb = np.clip(rgb + np.random.default_rng(1).normal(0, 2.0, rgb.shape), 0, 255).astype(np.uint8)
    depth = np.full((480, 640), z_face + 0.03)
    depth[face | side] = z_face
    depth[stub] = z_face - 0.01
    depth = np.where(depth >= min_range, np.round(depth / 1e-3) * 1e-3, 0.0).astype(np.float32)
    return rgb, depth, (cx - 3 * half[0], cy - half[1], cx + 1.15 * half[0], cy + half[1])


def test_a_colour_s_extent_holds_the_pixels_within_its_tolerance_on_every_channel():
    """The piece is the pixels with |p - c| <= t on each channel, c the colour's whole levels: with c =
    (100.7, 40.2, 200.9) and t = 7.9, levels 93-107, 33-47 and 193-207. A rectangle at the edges of those
    (each channel at its end in turn) is the extent; a ring around it one level out is not in it."""
    from ckm_drake.target_measurement import colour_extent

    colour, level = np.array([100.7, 40.2, 200.9]), np.array([100, 40, 200])
    rgb = np.full((120, 160, 3), (0, 255, 0), np.uint8)
    rgb[40:80, 50:110] = level + 8 * np.array([1, 0, 0])  # the ring: one level out on the red channel
    rgb[44:76, 54:80] = level + [7, -7, 7]  # each channel at an end of its range
    rgb[44:76, 80:106] = level + [-7, 7, -7]
    extent, side = colour_extent(rgb, colour, (50, 40, 110, 80), tolerance=7.9)
    assert side == "" and extent.tolist() == [53.5, 43.5, 105.5, 75.5]
    ring, _ = colour_extent(rgb, colour, (50, 40, 110, 80), tolerance=8.0)
    assert ring.tolist() == [49.5, 39.5, 109.5, 79.5]


def test_a_plug_face_nearer_than_the_depth_s_range_is_followed_by_its_colour():
    """Seen at 0.13 m, the face is found in the depth image and its colour and size kept; at 0.10 m, where
    the depth image has none of it (its range starts at 0.11 m), it is found by its colour: its centre
    within 1.5 px, its Z within 2 %, the measurement the target's own (a stroke servos on it). Followed on
    to 0.07 m, where the image's left edge cuts it, its centre comes from its right edge and its shape.
    A face within 13 levels of its plate's colour (a dark plate, seen in a trial) is still told from it;
    one whose colour runs on into the plate's (the plate's colour) is not taken."""
    from ckm_drake.target_measurement import measure_target
    from ckm_drake.yolo import Detection

    def at(z, centre, face=None, colour=(62, 54, 74), plate=(232, 222, 180)):
        rgb, depth, box = plug_frame(z, centre, 0.11, colour, plate)
        detection = Detection(np.array(box), 0.9, "plug", 1)
        return measure_target(rgb, depth, INTR, detection, 0.0, "plug", 0.032, min_range=0.11, face=face)

    first = at(0.13, (300.0, 250.0))
    assert first.depth_source == "face" and first.face is not None
    for z in (0.125, 0.12):  # the scale's running mean over a few frames
        first = at(z, (302.0, 250.0), first.face)
    near = at(0.10, (310.0, 246.0), first.face)
    assert near.depth_source == "colour" and near.found
    assert np.linalg.norm(near.pixel - [310.0, 246.0]) < 1.5
    assert near.depth == pytest.approx(0.10, rel=0.02)
    track = near
    for z, u in zip((0.094, 0.088, 0.082, 0.077, 0.072), (280.0, 240.0, 200.0, 160.0, 120.0), strict=True):
        track = at(z, (u, 246.0), track.face)
        assert track.depth_source == "colour"
    assert track.pixel[0] - INTR.fx * 0.032 / 0.072 / 2 < 0  # cut by the image's edge
    assert np.linalg.norm(track.pixel - [120.0, 246.0]) < 2.0
    assert track.depth == pytest.approx(0.072, rel=0.02)
    dark = {"colour": (67, 59, 66), "plate": (80, 73, 71)}
    seen = at(0.12, (302.0, 250.0), **dark)
    assert at(0.10, (310.0, 246.0), seen.face, **dark).depth_source == "colour"
    plate_coloured = dataclasses.replace(first.face, rgb=np.array([232.0, 222.0, 180.0]))
    assert at(0.10, (310.0, 246.0), plate_coloured, colour=(232, 222, 180)).depth_source != "colour"


def test_the_tracker_keeps_a_plug_s_face_across_a_frame_where_it_is_not_found():
    """Frames 0.1 s apart: the face in the depth image with YOLO's box; nearer than the depth's range, by
    its colour; a frame where neither YOLO nor the colour finds it (nothing valid, the face kept); then,
    still without YOLO, found again by its colour where it has moved."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.sensors import ImageDepth32F

    from ckm_drake.images import rgb_to_image
    from ckm_drake.yolo import Detection
    from systems.target_tracker import TargetTracker
    from systems.yolo_detector import DetectionResult

    builder = DiagramBuilder()
    tracker = builder.AddSystem(TargetTracker(INTR, "plug", 0.032, period=0.1, offset=0.0, min_range=0.11))
    simulator = Simulator(builder.Build())
    context = tracker.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    frames = [(0.12, 300.0, True, None), (0.108, 306.0, True, None), (0.105, 309.0, False, (120, 200, 90)),
              (0.102, 312.0, False, None)]  # fmt: skip
    seen = []
    for k, (z, u, yolo, colour) in enumerate(frames):
        rgb, depth, box = plug_frame(z, (u, 246.0), 0.11, *([colour] if colour else []))
        image = ImageDepth32F(640, 480)
        image.mutable_data[:, :, 0] = depth
        tracker.GetInputPort("rgb_image").FixValue(context, rgb_to_image(rgb))
        tracker.GetInputPort("depth_image").FixValue(context, image)
        detections = (Detection(np.array(box), 0, "plug", 0.9),) if yolo else ()
        tracker.GetInputPort("detections").FixValue(context, DetectionResult(detections, 0.1 * k))
        simulator.AdvanceTo(0.1 * k + 0.05)
        seen.append(tracker.GetOutputPort("target").Eval(context))
    assert [m.depth_source for m in seen] == ["face", "colour", "", "colour"]
    assert not seen[2].valid and seen[2].face is not None
    assert np.linalg.norm(seen[3].pixel - [312.0, 246.0]) < 1.5
    assert seen[3].depth == pytest.approx(0.102, rel=0.02)


def test_detect_turns_left_to_find_a_target_hidden_at_the_image_s_left():
    """The socket 5 cm to the camera's left, where the held plug hides the image (x < 250 px): unseen, the
    detect phase turns the camera left until it appears, then aligns; seen nowhere, it fails as a lost
    detection once the search is over."""
    c = config("plugin")
    X_WR = RigidTransform(RollPitchYaw(np.radians([0.0, 180.0, 0.0])), [-0.05, 0.0, 0.3])

    def run(visible) -> tuple:
        X_WC, state = RigidTransform(), initial_state(c)
        for k in range(int(8.0 * 30)):
            t = k / 30
            m = measure(X_WC, X_WR, t)
            if not visible(m):
                m = TargetMeasurement(time=t)
            state, V = step(c, state, t, m, X_WC.GetAsMatrix4())
            if state.phase in (Phase.ALIGN, Phase.FAILED):
                return state, t
            X_WC = twist_exp(X_WC, V, 1 / 30)
        return state, t

    state, t = run(lambda m: m.pixel[0] > 250)
    assert state.phase is Phase.ALIGN and t < c.settle + c.search_after + c.search_angle / c.search_rate
    state, t = run(lambda m: False)
    assert state.phase is Phase.FAILED and state.reason == "lost detection"
    assert t == pytest.approx(c.settle + c.search_angle / c.search_rate + c.lost_timeout, abs=2 / 30)


def blind_late(state, m):
    """The camera loses the target 0.8 s into the stroke (``run_phases``' ``alter``)."""
    if state.phase is Phase.STROKE and m.time - state.since > 0.8:
        return TargetMeasurement(time=m.time)
    return m


@pytest.mark.parametrize("scale", [0.85, 1.0, 1.2])
def test_a_blind_stroke_ends_at_the_grasp_however_far_off_the_estimate_is_along_the_axis(scale):
    """Unplug's camera loses the plug's face 0.8 s into its stroke (below the depth's range) and goes on
    blind. The real camera moves ``scale`` times as far as the estimate says; the task measures that ratio
    from the face's Z while it sees it, and the blind part ends with the jaws at the grasp point (the
    target ``target_offset`` ahead) within 1 mm. Going on at the servo's averaged speed instead overshot by
    6-9 mm here (its first second still catches up with the moving goal) and by 8 mm in a trial."""
    c = config("unplug", stroke=0.07)
    _, state, p_RG = run_phases(c, lambda t: True, alter=blind_late, scale=scale)
    assert state.phase is Phase.DONE and state.approach_ratio == pytest.approx(scale, rel=0.02)
    assert p_RG[2] == pytest.approx(c.target_offset, abs=1e-3) and np.hypot(*p_RG[:2]) < 1e-3


@pytest.mark.parametrize("press_speed", [0.0, 0.03])
@pytest.mark.parametrize("scale", [0.85, 1.2])
def test_the_press_goes_its_length_in_truth_however_far_off_the_estimate_is(scale, press_speed):
    """Plug-in's stroke presses ``press`` past full insertion, the real camera moving ``scale`` times as far
    as the estimate says, blind from 0.8 s into the stroke (the servo's average still catching up with its
    moving goal). With nothing in the way (no socket's contacts), the jaws end the press its length past
    the final pose within 1.5 mm: the lead over the tip that pushes is the plan's in truth. At the servo's
    averaged speed the camera ran on past the socket's face here (the average still held the catch-up), and
    a trial's press fell 25 % short (the estimate's Jacobian). At a ``press_speed`` of its own (0: the
    stroke's), the press takes its length over that speed."""
    press = 0.05
    c = config("plugin", stroke=0.07 + press, press_speed=press_speed)
    visited, state, p_RG = run_phases(c, lambda t: True, alter=blind_late, scale=scale)
    assert state.phase is Phase.DONE and state.approach_ratio == pytest.approx(scale, rel=0.03)
    assert p_RG[2] == pytest.approx(c.target_offset - press, abs=1.5e-3)
    times = dict(visited)
    expected = c.standoff / c.stroke_speed + press / (press_speed or c.stroke_speed)
    assert times[Phase.GRIP] - times[Phase.STROKE] == pytest.approx(expected, abs=1 / 15)


@pytest.mark.parametrize("press_speed", [0.01, 0.03])
def test_a_faster_press_keeps_the_sideways_correction_per_unit_of_travel(press_speed):
    """The real camera goes 2 % of its travel along the axis sideways (a Jacobian that turns it), and the
    press is blind from where the blades hide the slots. The lateral correction the camera found in the
    servoed part is per unit of travel: a press three times as fast keeps the jaws within 0.2 mm of the
    axis at the press's end, like the stroke's own pace (left at the servo's pace, 0.7 mm off)."""
    press = 0.05
    c = config("plugin", stroke=0.07 + press, press_speed=press_speed, align_frames=10)
    shear = [[0.0, 0.0, 0.02], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]

    def blind(state, m):
        return m if camera_needed(c, state, m.time) else TargetMeasurement(time=m.time)

    _, state, p_RG = run_phases(c, lambda t: True, alter=blind, shear=shear)
    assert state.phase is Phase.DONE
    assert np.hypot(*p_RG[:2]) < 2e-4


@pytest.mark.parametrize("task", ["unplug", "plugin"])
def test_frames_taken_only_when_the_task_can_use_them_change_nothing(task):
    """``camera_needed`` rests the camera (no frame rendered, detected or tracked; the tracker holds its last
    measurement) while no phase would use a frame: every phase starts at the same instant and the grip
    begins at the same pose, to the last bit, as with a frame every period, and most frames are saved."""
    c = config(task, stroke=0.07 if task == "unplug" else 0.076)
    everything = run_phases(c, lambda t: True)
    taken, held = [], [TargetMeasurement()]

    def camera(state, m):
        if not camera_needed(c, state, m.time):
            return held[0]
        taken.append(m.time)
        held[0] = m
        return m

    rested = run_phases(c, lambda t: True, alter=camera)
    assert rested[0] == everything[0] and rested[1].phase is everything[1].phase is Phase.DONE
    assert np.array_equal(rested[2], everything[2])
    times = dict(everything[0])
    assert min(taken) >= times[Phase.DETECT] and max(taken) < times[Phase.GRIP]  # not settling, nor after
    blind = c.stroke - c.standoff + c.blind_standoff  # the stroke's blind part [m]
    assert times[Phase.GRIP] - max(taken) == pytest.approx(blind / c.stroke_speed, abs=2 / 30)
    assert len(taken) < 0.5 * 40 * 30


def _aligned_stream(task: str):
    """The task in its align phase with the camera exactly at the goal: every perfect measurement is on
    target (errors about 0). Returns (config, state, X_WC, X_WR)."""
    from ckm_drake.plug_task import TaskState

    c = config(task, align_frames=6)
    X_WR = RigidTransform(RollPitchYaw(np.radians([0.0, 180.0, 0.0])), [0.0, 0.0, 0.3])
    X_WG_goal = X_WR @ RigidTransform(
        RollPitchYaw(np.radians([0.0, 180.0, 0.0])), [0, 0, c.target_offset + c.standoff]
    )
    X_WC = X_WG_goal @ X_TG.inverse() @ X_TC
    state = TaskState(phase=Phase.ALIGN, since=0.0, normal_W=tuple(X_WR.rotation().col(2)), last_seen=0.0)
    return c, state, X_WC, X_WR


@pytest.mark.parametrize("task", ["plugin", "unplug"])
def test_the_align_ends_on_exactly_its_align_frames_th_good_frame(task):
    c, state, X_WC, X_WR = _aligned_stream(task)
    for k in range(c.align_frames):
        t = 0.1 + k / 30
        state, _ = step(c, state, t, measure(X_WC, X_WR, t), X_WC.GetAsMatrix4())
        expected = Phase.STROKE if k == c.align_frames - 1 else Phase.ALIGN
        assert state.phase is expected, f"frame {k + 1} of {c.align_frames}: {state.phase.name}"


@pytest.mark.parametrize("age", [0.2, 1.0])
def test_a_stale_measurement_holds_still_and_keeps_the_count(age):
    """A measurement older than frame_age is no evidence either way: the camera holds still, and the next
    fresh good frame ends the align."""
    c, state, X_WC, X_WR = _aligned_stream("plugin")
    t = 0.1
    for _ in range(c.align_frames - 1):
        state, _ = step(c, state, t, measure(X_WC, X_WR, t), X_WC.GetAsMatrix4())
        t += 1 / 30
    assert state.good_frames == c.align_frames - 1
    stale = measure(X_WC, X_WR, t - age)  # on target, but older than frame_age (0.1 s)
    state, twist = step(c, state, t, stale, X_WC.GetAsMatrix4())
    assert state.phase is Phase.ALIGN and state.good_frames == c.align_frames - 1 and not np.any(twist)
    state, _ = step(c, state, t + 1 / 30, measure(X_WC, X_WR, t + 1 / 30), X_WC.GetAsMatrix4())
    assert state.phase is Phase.STROKE


def _rolled_stream(c, state, X_WC, X_WR, rolls_deg, every=1):
    """Steps through measurements whose roll is off by ``rolls_deg``, each used on ``every`` steps (a
    detector's rhythm: the same reading, still fresh); returns the phase after each new reading."""
    phases, t = [], 0.1
    for roll in rolls_deg:
        m = measure(X_WC, X_WR, t)
        m = dataclasses.replace(m, roll=m.roll + np.radians(roll))
        state, _ = step(c, state, t, m, X_WC.GetAsMatrix4())
        phases.append(state.phase)
        for _ in range(every - 1):
            t += 1 / 30
            state, _ = step(c, state, t, m, X_WC.GetAsMatrix4())  # the same measurement again: not fresh
        t += 1 / 30
    return phases


def test_the_align_converges_on_a_noisy_rhythmic_stream_at_the_tolerance_edge():
    """Roll 0.9 degrees (tolerance 1) with every fifth reading at 1.3 (quantized, or a frame from the other
    half of the detector's rhythm), each reading used on three steps: align_frames good readings in a row
    never come, yet the align has converged, and ends once align_frames of the last readings say so."""
    c, state, X_WC, X_WR = _aligned_stream("plugin")
    rolls = [1.3 if k % 5 == 4 else 0.9 for k in range(60)]
    phases = _rolled_stream(c, state, X_WC, X_WR, rolls, every=3)
    assert Phase.STROKE in phases
    assert phases.index(Phase.STROKE) == c.align_frames  # one reading more than a clean stream


def test_the_align_does_not_end_where_most_readings_are_outside_the_tolerance():
    c, state, X_WC, X_WR = _aligned_stream("plugin")
    rolls = [0.9 if k % 3 == 0 else 1.15 for k in range(120)]  # a third within
    assert Phase.STROKE not in _rolled_stream(c, state, X_WC, X_WR, rolls)
