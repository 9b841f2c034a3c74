"""The CKM manipulator as a Drake MultibodyPlant: plates, universal joints, springs, sliders and cables.

Per module, 5 plates are rigid bodies; plate j+1 hangs from plate j through a universal joint halfway
between them, modelled as a revolute joint about x, a light cross body and a revolute joint about y (so
that joint springs and tendon constraints, which take single-dof joints, apply). The compression springs
between the plates are joint springs. Nine prismatic sliders (the sliding tables) with PD actuators pull
nine cables, each a unilateral ``AddTendonConstraint``:

    l(q) = sum_j (r_y a_j - r_x b_j) + s - pretension_stretch <= 0

where (r_x, r_y) is the cable's hole on the plate, a_j, b_j the x and y angles of joint j of its own module
(a cable of a distal module runs through the proximal modules in a spring sheath, paper section 3.1, so it
sees only its own module's joints) and s the slider pull. This is the first-order length change of a
cable across a universal joint (exact for a cable through holes at equal height on both plates, to second
order in the joint angles); it is what the constant-curvature formula l_C = l - d_C theta cos(phi_C)
becomes for a jointed backbone. With l(q) > 0 the cable is stretched and pulls; below it goes slack.

Two modes share the geometry: ``tendon`` (the dynamics above, SAP solver, gravity on) and ``kinematic``
(no sliders or cables; joint positions come from arc parameters, for drawing and fast runs).
"""

import dataclasses
from pathlib import Path

import numpy as np
from pydrake.geometry import Box, Cylinder, SceneGraph
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    PdControllerGains,
    PrismaticJoint,
    RevoluteJoint,
    RevoluteSpring,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.framework import DiagramBuilder

from ckm_drake.declared import param
from ckm_drake.params import TOOL_NAMES, RobotParams


@dataclasses.dataclass
class PlantParams:
    """How the robot is simulated: the solver and the values only a simulation needs (damping, the slider
    servos). The robot's physical values (springs, cables, masses) are the robot description's
    (``RobotParams.physical``). All are assumed: the paper gives none of them."""

    mode: str = param("tendon", choices=("tendon", "kinematic"))
    """'tendon' (cable-driven dynamics) or 'kinematic' (joint positions from arc parameters)."""
    time_step: float = param(2e-3, unit="s", range=(0.0001, 0.01))
    """Discrete step of the SAP solver [s]."""
    gravity: bool = True
    joint_damping: float = param(0.1, unit="N m s/rad", range=(0.0001, 100.0))
    """Viscous damping of every revolute joint [N m s/rad] (field notes: >= 1e-4 keeps the chain stable);
    with the cable damping it settles a step in about 1 s, as friction in the spring sheaths would."""
    cable_damping: float = param(1000.0, unit="N s/m", range=(0.0, 100000.0))
    """Axial damping of a cable [N s/m] (friction in the brake housings and sheaths)."""
    slider_mass: float = param(0.15, unit="kg", range=(0.001, 10.0))
    """Moving mass of one sliding table [kg]."""
    slider_kp: float = param(1.0e6, unit="N/m", range=(1.0, 100000000.0))
    """Slider position gain [N/m]: lead-screw tables are nearly rigid (implicit PD in SAP, so stable)."""
    slider_kd: float = param(1000.0, unit="N s/m", range=(0.0, 1000000.0))
    """Slider velocity gain [N s/m]."""
    robot_file: str = ""
    """The simulated physical robot's description (a robot YAML, ``--plant-robot``); '': the scenario's
    ``robot``, the model the controllers and the estimate use."""
    spring_rate_scale: float = param(1.0, unit="", range=(0.1, 10.0))
    """The simulated robot's spring rate, as a multiple of its description's (a mismatch to sweep)."""
    payload_scale: float = param(1.0, unit="", range=(0.0, 10.0))
    """The simulated robot's payload mass, as a multiple of its description's (a mismatch to sweep)."""


def simulated_robot(model: RobotParams, params: PlantParams) -> RobotParams:
    """The physical robot the plant is built from: ``params.robot_file``'s description (else ``model``),
    its spring rate and payload scaled by ``params``. ValueError naming ``plant.robot_file`` where that
    file cannot be read."""
    robot = model
    if params.robot_file:
        from ckm_drake.params import load_robot_params

        if not Path(params.robot_file).is_file():
            raise ValueError(f"plant.robot_file {params.robot_file}: no such file; allowed: a robot YAML")
        try:
            robot = load_robot_params(params.robot_file)
        except (RuntimeError, ValueError) as e:
            raise ValueError(f"plant.robot_file {params.robot_file}: {' '.join(str(e).split())}") from e
    if params.spring_rate_scale == 1.0 and params.payload_scale == 1.0:
        return robot
    physical = dataclasses.replace(
        robot.physical,
        spring_rate=robot.physical.spring_rate * params.spring_rate_scale,
        payload_mass=robot.physical.payload_mass * params.payload_scale,
    )
    return dataclasses.replace(robot, physical=physical)


_PLATE_COLOR = np.array([0.85, 0.55, 0.2, 1.0])
_ROD_COLOR = np.array([0.3, 0.3, 0.35, 1.0])
_SLIDER_COLOR = np.array([0.2, 0.4, 0.8, 1.0])


@dataclasses.dataclass
class CkmPlant:
    """What the builder made: the plant and the indices the systems need."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    robot_params: RobotParams
    plant_params: PlantParams
    bending_joints: list
    """Per module, per universal joint, the pair (joint about x, joint about y)."""
    slider_joints: list
    """The 9 prismatic slider joints in cable order (CKM1 L1, L2, L3, CKM2 L1, ...); empty if kinematic."""
    tendon_ids: list
    pretension_stretch: float
    """Cable stretch at the straight pose with the sliders at home [m]."""

    @property
    def mode(self) -> str:
        return self.plant_params.mode

    def bending_position_indices(self) -> np.ndarray:
        """Indices into the plant's q of the bending joints: module by module, joint by joint, (x, y)."""
        return np.array(
            [j.position_start() for module in self.bending_joints for pair in module for j in pair]
        )

    def slider_position_indices(self) -> np.ndarray:
        return np.array([j.position_start() for j in self.slider_joints], dtype=int)


def bending_joint_angles(robot: RobotParams, u) -> np.ndarray:
    """Universal-joint angles (..., modules, joints, 2) = (a about x, b about y) for bending coordinates u.

    Each module's bending theta = kappa l (cos phi, sin phi) is shared equally by its joints:
    a_j = -theta_y / n, b_j = theta_x / n, which is what the cables command (sum_j a_j = -theta_y and
    sum_j b_j = theta_x make every cable length match l - d_C theta cos(phi_C)) and what equal joint
    springs settle to.
    """
    u = np.asarray(u, float)
    M = robot.num_modules
    theta = u.reshape(u.shape[:-1] + (M, 2)) * np.array(robot.lengths)[:, None]
    out = []
    for i, module in enumerate(robot.modules):
        n = module.num_plates - 1
        ab = np.stack([-theta[..., i, 1], theta[..., i, 0]], -1) / n
        out.append(np.repeat(ab[..., None, :], n, axis=-2))
    return np.stack(out, -3)


def bending_from_joint_angles(robot: RobotParams, angles) -> np.ndarray:
    """Inverse of :func:`bending_joint_angles` for any joint angles: the bending coordinates u whose
    cable lengths equal those of the jointed backbone (theta_x = sum b_j, theta_y = -sum a_j)."""
    angles = np.asarray(angles, float)
    sums = angles.sum(-2)  # (..., modules, 2)
    theta = np.stack([sums[..., 1], -sums[..., 0]], -1)
    u = theta / np.array(robot.lengths)[:, None]
    return u.reshape(u.shape[:-2] + (-1,))


def _plate_inertia(mass: float, radius: float, thickness: float) -> SpatialInertia:
    return SpatialInertia(mass, np.zeros(3), UnitInertia.SolidCylinder(radius, thickness, [0, 0, 1]))


def _add_visual(plant, body, X_BG, shape, name, color) -> None:
    plant.RegisterVisualGeometry(body, X_BG, shape, name, color)


def plant_config(time_step: float) -> MultibodyPlantConfig:
    """The discrete plant's configuration (the robot's, and the plug's tests'): SAP, its near-rigid threshold
    at 0.01 rather than the default 1.0. At 1.0 SAP caps a light body's contact stiffness at what the step
    can take: the 35 g plug's blade corners sank 0.3-1 mm into the socket at 2 ms, as deep as its chamfers
    and clearances, and caught where its boxes meet (probed: three of the plug-in jams). The threshold
    touches contact only: a heart run (no contact) gives the same CSV to every digit."""
    return MultibodyPlantConfig(
        time_step=time_step, discrete_contact_approximation="sap", sap_near_rigid_threshold=0.01
    )


def add_ckm_plant(
    builder: DiagramBuilder, robot: RobotParams, params: PlantParams | None = None, before_finalize=None
) -> CkmPlant:
    """Adds the robot's plant and a SceneGraph to ``builder``; returns the finalized plant and its indices.

    ``before_finalize(plant)``, if given, adds an experiment's bodies and constraints (a free plug, a weld
    to the tip) once the robot's bodies exist and before the plant is finalized.

    In kinematic mode the plant is not added to the diagram (it has no dynamics to run): its geometry is
    driven from joint positions by a ``MultibodyPositionToGeometryPose`` (see ``systems/``).
    """
    params = params or PlantParams()
    if params.mode not in ("tendon", "kinematic"):
        raise ValueError(f"PlantParams.mode = {params.mode!r}; allowed: 'tendon', 'kinematic'")
    if not params.time_step > 0:
        raise ValueError(f"PlantParams.time_step = {params.time_step}; allowed: > 0")
    if params.mode == "tendon":
        plant, scene_graph = AddMultibodyPlant(plant_config(params.time_step), builder)
    else:
        scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
        plant = MultibodyPlant(0.0)
        plant.RegisterAsSourceForSceneGraph(scene_graph)
    if not params.gravity:
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    instance = plant.AddModelInstance("ckm")
    bending_joints = _add_backbone(plant, instance, robot, params)
    slider_joints, tendon_ids, stretch = [], [], 0.0
    if params.mode == "tendon":
        slider_joints = _add_sliders(plant, robot, params)
        stretch = robot.physical.pretension / robot.physical.cable_stiffness
        tendon_ids = _add_cables(plant, robot, params, bending_joints, slider_joints, stretch)
    if before_finalize is not None:
        before_finalize(plant)
    plant.Finalize()
    return CkmPlant(plant, scene_graph, robot, params, bending_joints, slider_joints, tendon_ids, stretch)


def _add_backbone(plant, instance, robot: RobotParams, params: PlantParams) -> list:
    parent_frame, X_parent = plant.world_frame(), RigidTransform()
    bending_joints = []
    for i, module in enumerate(robot.modules):
        # Three springs at radius d_C, at 120 degrees: bending stiffness (3/2) k d_C^2 about any axis.
        k_joint = 1.5 * robot.physical.spring_rate * module.cable_offset**2
        half = module.length / (2 * (module.num_plates - 1))
        plates = []
        for j in range(module.num_plates):
            mass = module.plate_mass
            body = plant.AddRigidBody(
                f"ckm{i + 1}_plate{j}",
                instance,
                _plate_inertia(mass, module.plate_radius, module.plate_thickness),
            )
            _add_visual(
                plant,
                body,
                RigidTransform(),
                Cylinder(module.plate_radius, module.plate_thickness),
                f"ckm{i + 1}_plate{j}_disc",
                _PLATE_COLOR,
            )
            for side in (+1,) if j == 0 else (-1,) if j == module.num_plates - 1 else (-1, +1):
                _add_visual(
                    plant,
                    body,
                    RigidTransform([0, 0, side * half / 2]),
                    Cylinder(0.004, half),
                    f"ckm{i + 1}_plate{j}_rod{side:+d}",
                    _ROD_COLOR,
                )
            plates.append(body)
        plant.WeldFrames(parent_frame, plates[0].body_frame(), X_parent)
        pairs = []
        for j in range(1, module.num_plates):
            joint_frame = plant.AddFrame(
                FixedOffsetFrame(
                    f"ckm{i + 1}_joint{j}_on_plate{j - 1}",
                    plates[j - 1].body_frame(),
                    RigidTransform([0, 0, half]),
                )
            )
            child_frame = plant.AddFrame(
                FixedOffsetFrame(
                    f"ckm{i + 1}_joint{j}_on_plate{j}", plates[j].body_frame(), RigidTransform([0, 0, -half])
                )
            )
            cross = plant.AddRigidBody(
                f"ckm{i + 1}_cross{j}", instance, _plate_inertia(robot.physical.cross_mass, 0.006, 0.006)
            )
            jx = plant.AddJoint(
                RevoluteJoint(
                    f"ckm{i + 1}_joint{j}_x", joint_frame, cross.body_frame(), [1, 0, 0], params.joint_damping
                )
            )
            jy = plant.AddJoint(
                RevoluteJoint(
                    f"ckm{i + 1}_joint{j}_y", cross.body_frame(), child_frame, [0, 1, 0], params.joint_damping
                )
            )
            limit = np.radians(robot.limits.max_bending_deg)  # no joint bends a module past its limit
            for joint in (jx, jy):
                joint.set_position_limits([-limit], [limit])
                plant.AddForceElement(RevoluteSpring(joint, 0.0, k_joint))
            pairs.append((jx, jy))
        bending_joints.append(pairs)
        tip = plates[-1]
        if i < robot.num_modules - 1:
            turn = RotationMatrix.MakeZRotation(np.radians(robot.connector_turns_deg[i]))
            d = robot.connector_lengths[i]
            X_parent = RigidTransform(turn, [0, 0, d])
            _add_visual(
                plant,
                tip,
                RigidTransform([0, 0, d / 2]),
                Cylinder(0.012, d),
                f"ckm{i + 1}_connector",
                _ROD_COLOR,
            )
            parent_frame = tip.body_frame()
    tip_frame = plant.AddFrame(FixedOffsetFrame("tip", tip.body_frame(), RigidTransform()))
    payload = plant.AddRigidBody(
        "payload",
        instance,
        SpatialInertia(robot.physical.payload_mass, np.zeros(3), UnitInertia.SolidBox(0.02, 0.02, 0.04)),
    )
    plant.WeldFrames(tip_frame, payload.body_frame(), RigidTransform([0, 0, robot.physical.payload_offset]))
    _add_visual(plant, payload, RigidTransform(), Box(0.02, 0.02, 0.04), "payload", _SLIDER_COLOR)
    for name in TOOL_NAMES:  # each tool at its own pose, the one the controllers read
        plant.AddFrame(FixedOffsetFrame(name, tip_frame, RigidTransform(robot.tools.X_TE(name))))
    return bending_joints


def _add_sliders(plant, robot: RobotParams, params: PlantParams) -> list:
    """Nine sliding tables in a 3 x 3 block beside the base (section 3.1), moving along x."""
    instance = plant.AddModelInstance("ckm_sliders")
    joints = []
    for k in range(3 * robot.num_modules):
        layer, col = divmod(k, 3)
        body = plant.AddRigidBody(
            f"slider{k + 1}",
            instance,
            SpatialInertia(params.slider_mass, np.zeros(3), UnitInertia.SolidBox(0.04, 0.03, 0.02)),
        )
        _add_visual(plant, body, RigidTransform(), Box(0.04, 0.03, 0.02), f"slider{k + 1}", _SLIDER_COLOR)
        X_WF = RigidTransform([-0.25, 0.05 * (col - 1), -0.05 - 0.04 * layer])
        rail = plant.AddFrame(FixedOffsetFrame(f"slider{k + 1}_rail", plant.world_frame(), X_WF))
        joint = plant.AddJoint(PrismaticJoint(f"slider{k + 1}", rail, body.body_frame(), [-1, 0, 0]))
        joint.set_position_limits([robot.sliders.lower[k]], [robot.sliders.upper[k]])
        joint.set_default_translation(robot.sliders.home[k])
        actuator = plant.AddJointActuator(f"slider{k + 1}", joint)
        actuator.set_controller_gains(PdControllerGains(p=params.slider_kp, d=params.slider_kd))
        joints.append(joint)
    return joints


def _add_cables(plant, robot, params, bending_joints, slider_joints, stretch) -> list:
    ids = []
    for i, module in enumerate(robot.modules):
        for c, beta_deg in enumerate(module.cable_angles_deg):
            beta = np.radians(beta_deg)
            rx, ry = module.cable_offset * np.cos(beta), module.cable_offset * np.sin(beta)
            joints, coeffs = [], []
            for jx, jy in bending_joints[i]:
                joints += [jx.index(), jy.index()]
                coeffs += [ry, -rx]
            joints.append(slider_joints[3 * i + c].index())
            coeffs.append(1.0)
            ids.append(
                plant.AddTendonConstraint(
                    joints,
                    coeffs,
                    offset=stretch - robot.sliders.home[3 * i + c],  # the pull is s - home
                    lower_limit=-np.inf,
                    upper_limit=0.0,
                    stiffness=robot.physical.cable_stiffness,
                    damping=params.cable_damping,
                )
            )
    return ids
