"""The control LeafSystems, driven without a Simulator, then in small closed loops."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from ckm_drake.cables import robot_cable_lengths, slider_displacements
from ckm_drake.kinematics import (
    Coordinates,
    arc_to_bending_config,
    forward_kinematics,
    to_local,
    tool_jacobian,
)
from ckm_drake.params import PAPER_START_Q, RobotParams
from ckm_drake.resolved_rates import Task
from ckm_drake.servo import CameraIntrinsics, FeatureMeasurement, Gain, IbvsLaw, ImageToRobotMap
from systems.cable_mapper import CableMapper
from systems.camera_twist_to_base import CameraTwistToBase
from systems.eye_to_hand_servo import EyeToHandServo
from systems.ibvs_servo import IbvsServo
from systems.velocity_kinematics import VelocityKinematics

ROBOT = RobotParams()
CAM = CameraIntrinsics()


def update(system, context):
    """One periodic update, applied to the context."""
    state = system.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(state)


def test_ibvs_servo_matches_the_law_and_drops_stale_features():
    law = IbvsLaw(CAM, gain=Gain(1.5, 1.5))
    servo = IbvsServo(law, num_points=2, period=0.05, max_age=0.1)
    ctx = servo.CreateDefaultContext()
    pixels = np.array([[400.0, 300.0], [250.0, 200.0]])
    desired = np.array([320.0, 240.0, 240.0, 200.0])
    servo.GetInputPort("features").FixValue(ctx, FeatureMeasurement(pixels, time=0.0, valid=True))
    servo.GetInputPort("desired_features").FixValue(ctx, desired)
    servo.GetInputPort("depths").FixValue(ctx, [0.8, 0.9])
    update(servo, ctx)
    np.testing.assert_allclose(servo.GetOutputPort("V_C").Eval(ctx), law.twist(pixels, desired, [0.8, 0.9]))
    assert servo.GetOutputPort("tracking").Eval(ctx)[0] == 1.0
    ctx.SetTime(0.5)  # the same measurement is now 0.5 s old
    update(servo, ctx)
    np.testing.assert_array_equal(servo.GetOutputPort("V_C").Eval(ctx), np.zeros(6))
    assert servo.GetOutputPort("tracking").Eval(ctx)[0] == 0.0
    servo.GetInputPort("features").FixValue(ctx, FeatureMeasurement())  # no detection
    update(servo, ctx)
    assert servo.GetOutputPort("tracking").Eval(ctx)[0] == 0.0


ROTATED_MOUNT = RigidTransform(RollPitchYaw(np.radians([25.0, -40.0, 70.0])), [0.03, -0.01, 0.02])
"""A camera mounted turned and off the tip's axis: exercises the hand-eye rotation and the composition."""


def test_camera_twist_to_base_matches_finite_differences_of_the_camera_pose():
    """V_WC of the camera twist V_C that moving q along q_dot gives: against d/dt of X_WT(q) X_TC."""
    q = arc_to_bending_config(ROBOT, PAPER_START_Q)
    q_dot = np.array([0.8, -0.5, 1.2, 0.3, -0.9, 0.4])

    def X_WC(t):
        return RigidTransform(forward_kinematics(ROBOT, q + t * q_dot, Coordinates.BENDING)) @ ROTATED_MOUNT

    h = 1e-6
    X0, Xp, Xm = X_WC(0.0), X_WC(h), X_WC(-h)
    v_W = (Xp.translation() - Xm.translation()) / (2 * h)
    dR = (Xp.rotation().matrix() - Xm.rotation().matrix()) / (2 * h)
    W = dR @ X0.rotation().matrix().T
    w_W = np.array([W[2, 1], W[0, 2], W[1, 0]])
    R_WC = X0.rotation().matrix()
    V_C = np.concatenate([R_WC.T @ v_W, R_WC.T @ w_W])  # what the camera itself measures
    system = CameraTwistToBase(ROTATED_MOUNT)
    ctx = system.CreateDefaultContext()
    system.GetInputPort("X_WT").FixValue(
        ctx, RigidTransform(forward_kinematics(ROBOT, q, Coordinates.BENDING))
    )
    system.GetInputPort("V_C").FixValue(ctx, V_C)
    np.testing.assert_allclose(system.GetOutputPort("V_WC").Eval(ctx), np.concatenate([v_W, w_W]), atol=1e-7)
    origin = CameraTwistToBase(ROTATED_MOUNT, reference="base_origin")  # eq. 34: v at W's origin
    octx = origin.CreateDefaultContext()
    origin.GetInputPort("X_WT").FixValue(octx, system.GetInputPort("X_WT").Eval(ctx))
    origin.GetInputPort("V_C").FixValue(octx, V_C)
    expected_v = v_W - np.cross(w_W, X0.translation())
    np.testing.assert_allclose(origin.GetOutputPort("V_WC").Eval(octx)[:3], expected_v, atol=1e-7)


class _PointCamera(LeafSystem):
    """Plays the tip camera and a perfect detector: projects world points through the plant's true camera
    pose (truth.X_WT X_TC); also reports their depths."""

    def __init__(self, points_W, X_TC):
        super().__init__()
        self._p = np.asarray(points_W, float)
        self._X_TC = X_TC
        self._tip = self.DeclareAbstractInputPort("X_WT", AbstractValue.Make(RigidTransform()))
        self.DeclareAbstractOutputPort(
            "features", lambda: AbstractValue.Make(FeatureMeasurement()), self._calc_features
        )
        self.DeclareVectorOutputPort("depths", len(self._p), self._calc_depths)

    def _points_C(self, context):
        X_CW = (self._tip.Eval(context) @ self._X_TC).inverse()
        return (X_CW.GetAsMatrix4() @ np.c_[self._p, np.ones(len(self._p))].T)[:3].T

    def _calc_features(self, context, output):
        output.set_value(FeatureMeasurement(CAM.project(self._points_C(context)), context.get_time(), True))

    def _calc_depths(self, context, output):
        output.SetFromVector(self._points_C(context)[:, 2])


def test_eye_in_hand_chain_converges_on_the_kinematic_station():
    """IBVS -> camera twist to the base -> velocity kinematics -> the jointed robot, with a turned camera
    mount: the image features reach the desired ones, although the controller knows the tip only from its
    own constant-curvature estimate of the commanded bending (the jointed model differs by millimetres)."""
    from ckm_drake.plant import PlantParams
    from diagrams.stations.sim import make_sim_station

    X_TC = RigidTransform(RollPitchYaw(np.radians([0.0, 0.0, 60.0])), [0.03, 0.0, 0.02])
    u_goal = np.array([1.5, -1.0, -0.8, 1.2, 0.6, 0.4])
    X_WC_goal = RigidTransform(forward_kinematics(ROBOT, u_goal, Coordinates.BENDING)) @ X_TC
    corners = np.array([[-0.04, -0.03, 0.3], [0.04, -0.03, 0.3], [0.04, 0.03, 0.32], [-0.04, 0.03, 0.31]])
    points_W = (X_WC_goal.GetAsMatrix4() @ np.c_[corners, np.ones(4)].T)[:3].T
    desired = CAM.project(corners).reshape(-1)

    builder = DiagramBuilder()
    station_diagram, _ = make_sim_station(ROBOT, PlantParams(mode="kinematic"))
    station = builder.AddSystem(station_diagram)
    camera = builder.AddSystem(_PointCamera(points_W, X_TC))
    servo = builder.AddSystem(IbvsServo(IbvsLaw(CAM, gain=Gain(1.0, 1.0)), num_points=4, period=0.05))
    to_base = builder.AddSystem(CameraTwistToBase(X_TC))
    vk = builder.AddSystem(
        VelocityKinematics(ROBOT, np.zeros(6), task=Task.GEOMETRIC, period=0.01, X_TE=X_TC.GetAsMatrix4())
    )
    builder.Connect(station.GetOutputPort("truth.X_WT"), camera.GetInputPort("X_WT"))
    builder.Connect(camera.GetOutputPort("features"), servo.GetInputPort("features"))
    builder.Connect(camera.GetOutputPort("depths"), servo.GetInputPort("depths"))
    builder.Connect(servo.GetOutputPort("V_C"), to_base.GetInputPort("V_C"))
    builder.Connect(station.GetOutputPort("robot.X_WT"), to_base.GetInputPort("X_WT"))  # commanded, CC
    builder.Connect(to_base.GetOutputPort("V_WC"), vk.GetInputPort("task_velocity"))
    builder.Connect(vk.GetOutputPort("configuration"), station.GetInputPort("robot.bending_command"))
    diagram = builder.Build()
    desired_port = servo.GetInputPort("desired_features")
    simulator = Simulator(diagram)
    ctx = simulator.get_mutable_context()
    desired_port.FixValue(servo.GetMyContextFromRoot(ctx), desired)

    def pixel_error():
        m = camera.GetOutputPort("features").Eval(camera.GetMyContextFromRoot(ctx))
        return np.abs(m.pixels.reshape(-1) - desired).max()

    start = pixel_error()
    assert start > 30  # far from the goal at the straight pose
    simulator.AdvanceTo(8.0)
    assert pixel_error() < 0.5
    assert servo.GetOutputPort("tracking").Eval(servo.GetMyContextFromRoot(ctx))[0] == 1.0


def test_eye_to_hand_servo_moves_the_dot_towards_the_target():
    image_map = ImageToRobotMap(R=np.array([[-1e-3, 0.0], [0.0, 1e-3]]), T=np.zeros(2))
    servo = EyeToHandServo(image_map, Gain(2.0, 2.0), period=0.02)
    ctx = servo.CreateDefaultContext()
    servo.GetInputPort("features").FixValue(ctx, FeatureMeasurement(np.array([[330.0, 250.0]]), 0.0, True))
    servo.GetInputPort("desired_feature").FixValue(ctx, [320.0, 240.0])
    update(servo, ctx)
    v = servo.GetOutputPort("task_velocity").Eval(ctx)
    np.testing.assert_allclose(v, [2.0 * 10 * 1e-3, -2.0 * 10 * 1e-3, 0.0])  # R (-lambda e)
    # the map's inverse sends that velocity back to a pixel velocity that closes the error
    np.testing.assert_allclose(image_map.pixel_velocity(v[:2]), [-20.0, -20.0])


def test_velocity_kinematics_integrates_and_reports():
    u0 = arc_to_bending_config(ROBOT, PAPER_START_Q)
    vk = VelocityKinematics(ROBOT, u0, task=Task.POSITION, period=0.01)
    ctx = vk.CreateDefaultContext()
    vk.GetInputPort("task_velocity").FixValue(ctx, [0.0, 0.02, 0.0])
    p0 = forward_kinematics(ROBOT, u0, Coordinates.BENDING)[:3, 3]
    for _ in range(100):
        update(vk, ctx)
    u1 = vk.GetOutputPort("configuration").Eval(ctx)
    p1 = forward_kinematics(ROBOT, u1, Coordinates.BENDING)[:3, 3]
    np.testing.assert_allclose(p1 - p0, [0.0, 0.02, 0.0], atol=2e-4)  # 1 s at 20 mm/s, open loop Euler
    arc = vk.GetOutputPort("arc_parameters").Eval(ctx)
    np.testing.assert_allclose(forward_kinematics(ROBOT, arc)[:3, 3], p1, atol=1e-12)
    assert vk.GetOutputPort("saturated").Eval(ctx)[0] == 0.0


def test_velocity_kinematics_rejects_a_start_outside_the_limits():
    with pytest.raises(ValueError, match="bending angle"):
        VelocityKinematics(ROBOT, np.array([9.5, 0, 0, 0, 0, 0]))


class _TipPointController(LeafSystem):
    """V = k (p_target - FK(q)): closes the loop around the velocity kinematics."""

    def __init__(self, target, gain=3.0):
        super().__init__()
        self._target, self._gain = np.asarray(target), gain
        self._arc = self.DeclareVectorInputPort("arc_parameters", 9)
        self.DeclareVectorOutputPort("V_WE", 3, self._calc)

    def _calc(self, context, output):
        p = forward_kinematics(ROBOT, self._arc.Eval(context))[:3, 3]
        output.SetFromVector(self._gain * (self._target - p))


@pytest.mark.parametrize("coords", [Coordinates.BENDING, Coordinates.ARC])
def test_closed_loop_reaches_a_commanded_tip_point(coords):
    q0 = arc_to_bending_config(ROBOT, PAPER_START_Q) if coords is Coordinates.BENDING else PAPER_START_Q
    target = forward_kinematics(ROBOT, PAPER_START_Q)[:3, 3] + [0.03, 0.04, -0.01]
    builder = DiagramBuilder()
    vk = builder.AddNamedSystem("vk", VelocityKinematics(ROBOT, q0, coords=coords, period=0.01))
    ctrl = builder.AddNamedSystem("ctrl", _TipPointController(target))
    builder.Connect(vk.GetOutputPort("arc_parameters"), ctrl.get_input_port())
    builder.Connect(ctrl.get_output_port(), vk.GetInputPort("task_velocity"))
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(4.0)
    arc = vk.GetOutputPort("arc_parameters").Eval(vk.GetMyContextFromRoot(sim.get_context()))
    np.testing.assert_allclose(forward_kinematics(ROBOT, arc)[:3, 3], target, atol=1e-4)


def test_cable_mapper_maps_clamps_and_rate_limits():
    mapper = CableMapper(ROBOT, period=0.01, max_rate=0.05)
    ctx = mapper.CreateDefaultContext()
    mapper.GetInputPort("arc_parameters").FixValue(ctx, PAPER_START_Q)
    ideal = slider_displacements(
        ROBOT, robot_cable_lengths(ROBOT, to_local(ROBOT, PAPER_START_Q, Coordinates.ARC))
    )
    update(mapper, ctx)
    s = mapper.GetOutputPort("slider_setpoints").Eval(ctx)
    np.testing.assert_allclose(
        np.abs(s), np.minimum(np.abs(ideal), 0.05 * 0.01)
    )  # rate limited: 0.5 mm/update
    for _ in range(30):
        update(mapper, ctx)
    np.testing.assert_allclose(mapper.GetOutputPort("slider_setpoints").Eval(ctx), ideal, atol=1e-15)
    assert not mapper.GetOutputPort("clamped").Eval(ctx).any()
    # a bend beyond the travel is clamped and flagged
    big = PAPER_START_Q.copy()
    big[1] = np.radians(110) / 0.17  # 33 mm of cable change, past the 30 mm travel
    mapper.GetInputPort("arc_parameters").FixValue(ctx, big)
    for _ in range(200):
        update(mapper, ctx)
    s = mapper.GetOutputPort("slider_setpoints").Eval(ctx)
    assert np.max(np.abs(s)) == pytest.approx(0.030)
    assert mapper.GetOutputPort("clamped").Eval(ctx)[:3].any()


def test_cable_mapper_bad_arguments():
    with pytest.raises(ValueError, match="max_rate = -1"):
        CableMapper(ROBOT, max_rate=-1)


def test_one_slider_range_for_the_mapper_the_sink_and_the_estimator():
    """Home offsets and travel come from RobotParams.sliders: the mapper clamps about home, the estimator
    subtracts home, so the straight pose reads back straight wherever home is."""
    from ckm_drake.params import RobotParams, SliderParams
    from systems.slider_state_estimator import SliderStateEstimator

    home = np.linspace(-0.004, 0.004, 9)
    robot = RobotParams(sliders=SliderParams(travel=0.010, home_offsets=home.tolist()))
    mapper = CableMapper(robot, period=0.01, max_rate=10.0)
    ctx = mapper.CreateDefaultContext()
    np.testing.assert_allclose(mapper.GetOutputPort("slider_setpoints").Eval(ctx), home)  # starts at home
    big = PAPER_START_Q.copy()
    big[1] = np.radians(80) / 0.17
    mapper.GetInputPort("arc_parameters").FixValue(ctx, big)
    update(mapper, ctx)
    s = mapper.GetOutputPort("slider_setpoints").Eval(ctx)
    np.testing.assert_array_less(np.abs(s - home), 0.010 + 1e-12)
    assert np.isclose(np.abs(s - home).max(), 0.010)
    np.testing.assert_allclose(robot.sliders.clamp(home + 1.0), home + 0.010)
    estimator = SliderStateEstimator(robot)
    ectx = estimator.CreateDefaultContext()
    estimator.GetInputPort("slider_status").FixValue(ectx, home)
    np.testing.assert_allclose(estimator.GetOutputPort("estimated_bending").Eval(ectx), 0, atol=1e-12)


def test_velocity_kinematics_leaves_the_config_it_is_given_alone():
    from ckm_drake.resolved_rates import ResolvedRateConfig

    config = ResolvedRateConfig(task=Task.PAPER, max_damping=2e-3)
    vk = VelocityKinematics(ROBOT, np.zeros(6), task=Task.POSITION, config=config)
    assert config.task is Task.PAPER and config.max_damping == 2e-3  # the caller's object is unchanged
    assert vk.GetInputPort("task_velocity").size() == 3  # the task asked for: position, 3 rows
    again = VelocityKinematics(ROBOT, np.zeros(6), task=Task.PAPER, config=config)
    assert again.GetInputPort("task_velocity").size() == 5


def test_the_posture_term_pulls_towards_q_rest_in_the_null_space_only():
    """With no task velocity, one step is q_dot = -k (I - J+ J)(q - q_rest): it does not move the task, and
    it closes the distance to q_rest at the rate the null-space projection of the pull gives."""
    u0 = arc_to_bending_config(ROBOT, PAPER_START_Q)
    k, dt = 2.0, 0.01
    vk = VelocityKinematics(ROBOT, u0, task=Task.POSITION, period=dt, posture_gain=k, q_rest=np.zeros(6))
    ctx = vk.CreateDefaultContext()
    vk.GetInputPort("task_velocity").FixValue(ctx, [0.0, 0.0, 0.0])
    update(vk, ctx)
    q_dot = vk.GetOutputPort("configuration_rates").Eval(ctx)
    J = tool_jacobian(ROBOT, u0, Coordinates.BENDING)[1][:3]
    N = np.eye(6) - np.linalg.pinv(J) @ J
    np.testing.assert_allclose(J @ q_dot, 0.0, atol=1e-9)  # the tip holds still
    np.testing.assert_allclose(q_dot, -k * N @ u0, atol=1e-8)
    assert q_dot @ u0 < -0.1 * k * np.linalg.norm(N @ u0) ** 2  # towards q_rest = 0, not away
