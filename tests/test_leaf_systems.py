"""The plant adapters and sensors, each driven alone: outputs against independent formulas, round trips,
and each one's direct-feedthrough claim (a wrong claim breaks feedback loops or hides a delay)."""

import numpy as np
import pytest
from conftest import paper_eq11
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import ImageRgba8U

from ckm_drake.kinematics import Coordinates, arc_to_bending_config, forward_kinematics
from ckm_drake.params import PAPER_START_Q, RobotParams
from ckm_drake.plant import PlantParams, add_ckm_plant, bending_joint_angles
from systems.arc_forward_kinematics import ArcForwardKinematics
from systems.bending_to_joint_positions import BendingToJointPositions
from systems.cable_mapper import CableMapper
from systems.camera_sampler import CameraSampler
from systems.ckm_state_reader import CkmStateReader
from systems.laser_spot_projector import HIDDEN, LaserSpotProjector
from systems.slider_actuation import SliderActuation
from systems.slider_state_estimator import SliderStateEstimator

ROBOT = RobotParams()
U = arc_to_bending_config(ROBOT, PAPER_START_Q)


def feedthrough(system) -> set[tuple[str, str]]:
    return {
        (system.get_input_port(i).get_name(), system.get_output_port(o).get_name())
        for i in range(system.num_input_ports())
        for o in range(system.num_output_ports())
        if system.HasDirectFeedthrough(i, o)
    }


def paper_chain(q) -> np.ndarray:
    """Eq. 12-13 written out: each module's eq. 11 transform, then a connector (d along z, 180 deg)."""
    X = np.eye(4)
    for i in range(3):
        X = X @ paper_eq11(*q[3 * i : 3 * i + 3])
        if i < 2:
            C = np.diag([-1.0, -1.0, 1.0, 1.0])
            C[2, 3] = ROBOT.connector_lengths[i]
            X = X @ C
    return X


def test_arc_forward_kinematics_is_eq13_and_feeds_through():
    fk = ArcForwardKinematics(ROBOT)
    ctx = fk.CreateDefaultContext()
    q = np.array([0.3, 2.5, 0.17, 2.0, 1.5, 0.17, 4.0, 3.0, 0.17])
    fk.GetInputPort("arc_parameters").FixValue(ctx, q)
    X = fk.GetOutputPort("X_WT").Eval(ctx).GetAsMatrix4()
    np.testing.assert_allclose(X, paper_chain(q), atol=1e-12)
    assert feedthrough(fk) == {("arc_parameters", "X_WT")}


@pytest.mark.parametrize("q_arc", [PAPER_START_Q, np.array([5.0, 4.0, 0.17, 1.0, 0.5, 0.17, 3.0, 6.0, 0.17])])
def test_slider_state_estimator_inverts_the_cable_mapper(q_arc):
    """The constant-curvature estimate: bending -> cable lengths -> slider set-points -> estimator -> the
    same bending (a sign flip anywhere in the chain fails), and its tip pose is the forward kinematics of
    that bending."""
    mapper = CableMapper(ROBOT)
    setpoints = mapper.ideal_setpoints(q_arc)
    assert np.abs(setpoints).max() > 1e-3  # a real bend, not the straight pose
    estimator = SliderStateEstimator(ROBOT, "constant_curvature")
    ctx = estimator.CreateDefaultContext()
    estimator.GetInputPort("slider_status").FixValue(ctx, setpoints)
    u = arc_to_bending_config(ROBOT, q_arc)
    np.testing.assert_allclose(estimator.GetOutputPort("estimated_bending").Eval(ctx), u, atol=1e-9)
    X = estimator.GetOutputPort("X_WT").Eval(ctx).GetAsMatrix4()
    np.testing.assert_allclose(X, paper_chain(q_arc), atol=1e-9)
    assert feedthrough(estimator) == {
        (i, o) for i in ("slider_status", "held_mass") for o in ("estimated_bending", "X_WT")
    }


def test_slider_state_estimator_gives_the_equilibrium_and_its_bending():
    """The default estimate is the static equilibrium of the robot description's jointed model; its
    bending is the joints' (theta_x = sum b_j, theta_y = -sum a_j), and it sags below the constant-curvature
    pose of the same sliders."""
    from ckm_drake import equilibrium
    from ckm_drake.plant import bending_from_joint_angles

    setpoints = CableMapper(ROBOT).ideal_setpoints(PAPER_START_Q)
    estimator = SliderStateEstimator(ROBOT)
    ctx = estimator.CreateDefaultContext()
    estimator.GetInputPort("slider_status").FixValue(ctx, setpoints)
    eq = equilibrium.solve(equilibrium.static_model(ROBOT), setpoints)
    X = estimator.GetOutputPort("X_WT").Eval(ctx).GetAsMatrix4()
    np.testing.assert_array_equal(X, eq.X_WT)
    u = estimator.GetOutputPort("estimated_bending").Eval(ctx)
    np.testing.assert_array_equal(u, bending_from_joint_angles(ROBOT, equilibrium.joint_angles(ROBOT, eq.q)))
    assert X[2, 3] < paper_chain(PAPER_START_Q)[2, 3] - 0.01  # the sag
    assert feedthrough(estimator) == {
        (i, o) for i in ("slider_status", "held_mass") for o in ("estimated_bending", "X_WT")
    }
    estimator.GetInputPort("held_mass").FixValue(ctx, [0.035])  # a plug in the jaws
    held = equilibrium.solve(equilibrium.static_model(ROBOT), setpoints, held_mass=0.035)
    np.testing.assert_array_equal(estimator.GetOutputPort("X_WT").Eval(ctx).GetAsMatrix4(), held.X_WT)
    assert held.X_WT[2, 3] < X[2, 3]
    with pytest.raises(ValueError, match="estimate = 'gravity'; allowed"):
        SliderStateEstimator(ROBOT, "gravity")


def _plant(mode: str):
    builder = DiagramBuilder()
    ckm = add_ckm_plant(builder, ROBOT, PlantParams(mode=mode))
    return ckm


def test_ckm_state_reader_reads_the_plant_state():
    ckm = _plant("tendon")
    plant = ckm.plant
    reader = CkmStateReader(ckm)
    plant_ctx = plant.CreateDefaultContext()
    q = plant.GetPositions(plant_ctx).copy()
    q[ckm.bending_position_indices()] = bending_joint_angles(ROBOT, U).reshape(-1)
    sliders = np.linspace(-0.01, 0.01, 9)
    q[ckm.slider_position_indices()] = sliders
    plant.SetPositions(plant_ctx, q)
    ctx = reader.CreateDefaultContext()
    reader.GetInputPort("plant_state").FixValue(ctx, np.concatenate([q, np.zeros(plant.num_velocities())]))
    np.testing.assert_allclose(reader.GetOutputPort("estimated_bending").Eval(ctx), U, atol=1e-12)
    np.testing.assert_allclose(reader.GetOutputPort("slider_positions").Eval(ctx), sliders)
    X_WT = reader.GetOutputPort("X_WT").Eval(ctx)
    expected = plant.GetFrameByName("tip").CalcPoseInWorld(plant_ctx)
    np.testing.assert_allclose(X_WT.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-12)
    # the jointed tip is near the constant-curvature tip of the same bending (staircase and torsion)
    cc = forward_kinematics(ROBOT, U, Coordinates.BENDING)[:3, 3]
    assert 1e-5 < np.linalg.norm(X_WT.translation() - cc) < 0.01
    assert feedthrough(reader) == {
        ("plant_state", n) for n in ("X_WT", "estimated_bending", "slider_positions")
    }


def test_bending_to_joint_positions_shares_the_bending_and_feeds_through():
    ckm = _plant("kinematic")
    system = BendingToJointPositions(ckm)
    ctx = system.CreateDefaultContext()
    system.GetInputPort("bending").FixValue(ctx, U)
    q = system.GetOutputPort("positions").Eval(ctx)
    angles = q[ckm.bending_position_indices()].reshape(3, 4, 2)
    theta = U.reshape(3, 2) * 0.17
    np.testing.assert_allclose(angles[..., 1].sum(1), theta[:, 0], atol=1e-12)  # theta_x = sum of y angles
    np.testing.assert_allclose(angles[..., 0].sum(1), -theta[:, 1], atol=1e-12)  # theta_y = -sum of x angles
    np.testing.assert_allclose(angles, angles[:, :1, :].repeat(4, 1))  # shared equally by the 4 joints
    assert feedthrough(system) == {("bending", "positions")}


def test_slider_actuation_asks_for_the_setpoint_at_rest():
    system = SliderActuation(9)
    ctx = system.CreateDefaultContext()
    s = np.linspace(-0.02, 0.02, 9)
    system.GetInputPort("slider_setpoints").FixValue(ctx, s)
    np.testing.assert_array_equal(
        system.GetOutputPort("desired_state").Eval(ctx), np.concatenate([s, np.zeros(9)])
    )
    assert feedthrough(system) == {("slider_setpoints", "desired_state")}


def _projector(height: float):
    builder = DiagramBuilder()
    ckm = add_ckm_plant(builder, ROBOT, PlantParams(mode="kinematic"))
    projector = LaserSpotProjector(ckm.plant, ckm.scene_graph, height)
    body = ckm.plant.GetFrameByName("laser").body()
    X_BL = ckm.plant.GetFrameByName("laser").GetFixedPoseInBodyFrame()
    return projector, int(body.index()), X_BL, ckm.plant.num_bodies()


def test_laser_spot_projector_hits_the_screen_and_hides_a_miss():
    height = 1.0
    projector, index, X_BL, n = _projector(height)
    ctx = projector.CreateDefaultContext()
    poses = [RigidTransform()] * n

    def spot(X_WB):
        poses[index] = X_WB
        projector.GetInputPort("body_poses").FixValue(ctx, list(poses))
        return projector.GetOutputPort("p_WS").Eval(ctx).copy(), projector.GetOutputPort(
            "geometry_pose"
        ).Eval(ctx)

    # straight up from (0.1, 0.2, 0.6): the dot is straight above the laser
    X_WB = RigidTransform([0.1, 0.2, 0.6])
    p_WL = (X_WB @ X_BL).translation()
    p, _ = spot(X_WB)
    np.testing.assert_allclose(p, [p_WL[0], p_WL[1], height], atol=1e-12)
    # tilted 30 deg about x: the beam runs along (0, -sin, cos) from the laser
    R = RotationMatrix.MakeXRotation(np.radians(30))
    X_WB = RigidTransform(R, [0.0, 0.0, 0.6])
    X_WL = X_WB @ X_BL
    rise = height - X_WL.translation()[2]
    expected = X_WL.translation() + rise / np.cos(np.radians(30)) * np.array(
        [0, -np.sin(np.radians(30)), np.cos(np.radians(30))]
    )
    p, pose = spot(X_WB)
    np.testing.assert_allclose(p, expected, atol=1e-12)
    assert np.allclose(pose.value(next(iter(pose.ids()))).translation(), expected)
    # pointing down, or above the screen already: a miss is NaN and the dot is hidden below the floor
    for X_WB in (
        RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0, 0, 0.6]),
        RigidTransform([0, 0, 1.5]),
    ):
        p, pose = spot(X_WB)
        assert np.isnan(p).all()
        np.testing.assert_allclose(pose.value(next(iter(pose.ids()))).translation(), HIDDEN.translation())
    assert feedthrough(projector) == {("body_poses", "geometry_pose"), ("body_poses", "p_WS")}


def test_camera_sampler_holds_the_frame_and_its_time_without_feedthrough():
    sampler = CameraSampler(period=0.1)
    image = ImageRgba8U(4, 3)
    image.mutable_data[:] = 7
    simulator = Simulator(sampler)
    ctx = simulator.get_mutable_context()
    sampler.GetInputPort("rgb_image").FixValue(ctx, image)
    assert sampler.GetOutputPort("image_time").Eval(ctx)[0] == -1.0  # nothing taken yet
    simulator.AdvanceTo(0.25)
    assert sampler.GetOutputPort("image_time").Eval(ctx)[0] == pytest.approx(0.2)
    held = sampler.GetOutputPort("rgb_image").Eval(ctx)
    assert held.width() == 4 and held.height() == 3 and (held.data == 7).all()
    changed = ImageRgba8U(4, 3)
    changed.mutable_data[:] = 9
    sampler.GetInputPort("rgb_image").FixValue(ctx, changed)
    assert (sampler.GetOutputPort("rgb_image").Eval(ctx).data == 7).all()  # held until the next sample
    simulator.AdvanceTo(0.31)
    assert (sampler.GetOutputPort("rgb_image").Eval(ctx).data == 9).all()
    assert feedthrough(sampler) == set()
    sampler.GetInputPort("enabled").FixValue(ctx, [0.0])  # resting: nothing taken, the last frame held
    sampler.GetInputPort("rgb_image").FixValue(ctx, image)
    simulator.AdvanceTo(0.61)
    assert sampler.GetOutputPort("image_time").Eval(ctx)[0] == pytest.approx(0.3)
    assert (sampler.GetOutputPort("rgb_image").Eval(ctx).data == 9).all()
    sampler.GetInputPort("enabled").FixValue(ctx, [1.0])
    simulator.AdvanceTo(0.71)
    assert sampler.GetOutputPort("image_time").Eval(ctx)[0] == pytest.approx(0.7)
    assert (sampler.GetOutputPort("rgb_image").Eval(ctx).data == 7).all()


def test_the_kinematic_station_estimates_the_tip_from_the_commanded_bending():
    """Kinematic mode has no sliders: its robot.* outputs are the command and its constant-curvature pose,
    the same output names as the tendon mode's, beside the jointed chain's truth."""
    from ckm_drake.plant import PlantParams
    from diagrams.stations.sim import make_sim_station

    station, _ = make_sim_station(ROBOT, PlantParams(mode="kinematic"))
    tendon, _ = make_sim_station(ROBOT, PlantParams())
    outputs = {station.get_output_port(k).get_name() for k in range(station.num_output_ports())}
    assert outputs == {tendon.get_output_port(k).get_name() for k in range(tendon.num_output_ports())}
    ctx = station.CreateDefaultContext()
    u = np.array([2.0, -1.0, 1.5, 0.5, -0.8, 1.2])
    station.GetInputPort("robot.bending_command").FixValue(ctx, u)
    np.testing.assert_array_equal(station.GetOutputPort("robot.estimated_bending").Eval(ctx), u)
    X = station.GetOutputPort("robot.X_WT").Eval(ctx).GetAsMatrix4()
    np.testing.assert_allclose(X, forward_kinematics(ROBOT, u, Coordinates.BENDING), atol=1e-12)
    truth = station.GetOutputPort("truth.X_WT").Eval(ctx).translation()
    assert 0 < np.linalg.norm(truth - X[:3, 3]) < 0.02  # the jointed chain: millimetres off the arcs
