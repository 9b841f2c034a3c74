"""Robot parameters of the three-CKM continuum manipulator, in SI units.

Values from the paper (Actuators 2022, 11, 360) are marked "paper"; values the paper does not give are
marked "assumed" and were chosen to be plausible for the robot in its figures. Load a variant from YAML
with :func:`load_robot_params`.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw

from ckm_drake.declared import check, param


@dataclasses.dataclass
class CkmParams:
    """One continuum kinematic module: 5 plates, 4 universal joints, 3 cables, 3 springs."""

    length: float = 0.170
    """Backbone arc length l [m] (paper: 170 mm)."""

    cable_offset: float = 0.020
    """Distance d_C from the plate centre to each cable [m] (assumed)."""

    cable_angles_deg: list[float] = dataclasses.field(default_factory=lambda: [90.0, 210.0, 330.0])
    """Angular positions of cables L1, L2, L3 on the plate [deg] (paper eq. 7: phi_Ci = beta_i - phi)."""

    spring_angles_deg: list[float] = dataclasses.field(default_factory=lambda: [30.0, 150.0, 270.0])
    """Angular positions of the compression springs L4, L5, L6 [deg] (assumed: between the cables)."""

    num_plates: int = 5
    """Plates per module (paper: 5, so 4 universal joints)."""

    plate_radius: float = 0.030
    """Plate radius [m] (assumed)."""

    plate_thickness: float = 0.004
    """Plate thickness [m] (assumed)."""

    plate_mass: float = 0.020
    """Mass of one plate with its joint hardware [kg] (assumed: 3D-printed plate)."""


@dataclasses.dataclass
class LimitParams:
    """Limits of the arc parameters (paper Table 2) and of the springs (paper section 2.2)."""

    max_bending_deg: float = 90.0
    """Bending angle theta = kappa * l per module, in [0, max] [deg] (paper Table 2)."""

    spring_travel: float = 0.020
    """Largest change of a cable or spring length from straight, either way [m] (paper: +/-20 mm)."""

    min_length: float = 0.150
    """Shortest backbone length in the paper's variable-length form [m] (assumed: l0 - travel)."""

    max_length: float = 0.190
    """Longest backbone length in the paper's variable-length form [m] (assumed: l0 + travel)."""


@dataclasses.dataclass
class SliderParams:
    """The nine sliding tables' range, shared by the cable mapper, the Teensy sink, the estimator and the
    plant's slider joints, so that all of them clamp the same way."""

    travel: float = 0.030
    """Travel either way from home [m] (assumed; the springs allow 20 mm of cable change)."""
    home_offsets: list[float] = dataclasses.field(default_factory=lambda: [0.0] * 9)
    """Set-point of each slider at the straight pose [m], in the device's coordinates."""

    @property
    def home(self) -> np.ndarray:
        return np.asarray(self.home_offsets, float)

    @property
    def lower(self) -> np.ndarray:
        return self.home - self.travel

    @property
    def upper(self) -> np.ndarray:
        return self.home + self.travel

    def clamp(self, setpoints) -> np.ndarray:
        """Set-points [m] clipped to home +/- travel."""
        return np.clip(np.asarray(setpoints, float), self.lower, self.upper)

    def step_towards(self, previous, target, max_step: float) -> np.ndarray:
        """The set-points one update on from ``previous`` towards ``target`` [m]: within the travel, and
        at most ``max_step`` [m] each."""
        previous = np.asarray(previous, float)
        return previous + np.clip(self.clamp(target) - previous, -max_step, max_step)


@dataclasses.dataclass
class PhysicalParams:
    """The robot's physical values beside its geometry: what the simulated plant is built from and what
    the gravity-aware estimate (``ckm_drake/equilibrium.py``) assumes. The paper gives none of them: they
    are assumed until ``ckm calibrate robot`` fits them to a robot."""

    spring_rate: float = param(2000.0, unit="N/m", range=(10.0, 1000000.0))
    """Axial rate of one compression spring between two plates [N/m]. Three springs at radius d_C give
    each universal-joint axis a bending stiffness of (3/2) k d_C^2 (1.2 N m/rad for 2 kN/m, 20 mm)."""
    cable_stiffness: float = param(5.0e4, unit="N/m", range=(100.0, 10000000.0))
    """Axial stiffness of a steel cable with its routing [N/m] (about 0.5 mm wire over 0.5 m)."""
    pretension: float = param(30.0, unit="N", range=(0.0, 500.0))
    """Cable tension at the straight pose with the sliders at home [N]."""
    cross_mass: float = param(0.003, unit="kg", range=(0.0001, 1.0))
    """Mass of a universal joint's cross [kg]."""
    payload_mass: float = param(0.030, unit="kg", range=(0.0, 2.0))
    """The tools on the tip plate (a laser pointer, or a camera and a gripper) [kg]."""
    payload_offset: float = param(0.020, unit="m", range=(0.0, 0.2))
    """Height of the payload's centre of mass above the tip plate [m]."""


@dataclasses.dataclass
class ToolMount:
    """Where a tool sits on the tip plate: X_TE from xyz [m] and roll-pitch-yaw [deg] (extrinsic x-y-z)."""

    xyz: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy_deg: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])

    def X_TE(self) -> np.ndarray:
        """The tool frame E in the tip frame T (4x4)."""
        return RigidTransform(RollPitchYaw(np.radians(self.rpy_deg)), self.xyz).GetAsMatrix4()


@dataclasses.dataclass
class ToolParams:
    """Each tool's own pose on the tip plate, read by the plant (its frames) and by the controllers."""

    laser: ToolMount = dataclasses.field(default_factory=lambda: ToolMount(xyz=[0.0, 0.0, 0.040]))
    """The laser pointer, beam along its +z (eye-to-hand)."""
    camera: ToolMount = dataclasses.field(default_factory=lambda: ToolMount(xyz=[0.035, 0.0, 0.025]))
    """The tip camera's optical frame (x right, y down, z forward), beside the gripper (eye-in-hand)."""
    gripper: ToolMount = dataclasses.field(default_factory=lambda: ToolMount(xyz=[0.0, 0.0, 0.060]))
    """The gripper's grasp point between its fingers, approach along its +z."""

    def X_TE(self, name: str) -> np.ndarray:
        if name not in TOOL_NAMES:
            raise ValueError(f"tool = {name!r}; allowed: {', '.join(TOOL_NAMES)}")
        return getattr(self, name).X_TE()


TOOL_NAMES = ("laser", "camera", "gripper")

PAPER_START_Q = np.array([0.0, 3.0, 0.170, np.pi / 2, 2.0, 0.170, np.pi / 2, 1.0, 0.170])
"""The start configuration of the paper's section 3.2 in SI: [phi, kappa [1/m], l [m]] per module."""


@dataclasses.dataclass
class RobotParams:
    """The manipulator: three CKMs in series with two connectors (paper eq. 12-13)."""

    modules: list[CkmParams] = dataclasses.field(
        default_factory=lambda: [CkmParams(), CkmParams(), CkmParams()]
    )
    connector_lengths: list[float] = dataclasses.field(default_factory=lambda: [0.070, 0.090])
    """Connector offsets d1 (CKM1 -> CKM2) and d2 (CKM2 -> CKM3) along z [m] (paper)."""

    connector_turns_deg: list[float] = dataclasses.field(default_factory=lambda: [180.0, 180.0])
    """Turn of each connector about z [deg] (paper eq. 12: 180 degrees)."""

    limits: LimitParams = dataclasses.field(default_factory=LimitParams)
    sliders: SliderParams = dataclasses.field(default_factory=SliderParams)
    tools: ToolParams = dataclasses.field(default_factory=ToolParams)
    physical: PhysicalParams = dataclasses.field(default_factory=PhysicalParams)

    def __post_init__(self) -> None:
        validate_robot_params(self)

    @property
    def num_modules(self) -> int:
        return len(self.modules)

    @property
    def lengths(self) -> list[float]:
        return [m.length for m in self.modules]

    @property
    def max_bending(self) -> float:
        """Largest bending angle per module [rad]."""
        return math.radians(self.limits.max_bending_deg)


def validate_robot_params(params: RobotParams) -> None:
    """Raises ValueError naming the first bad value and its allowed range."""
    if len(params.modules) < 1:
        raise ValueError("RobotParams.modules: need at least one module")
    if len(params.connector_lengths) != len(params.modules) - 1:
        raise ValueError(
            f"RobotParams.connector_lengths has {len(params.connector_lengths)} entries; "
            f"{len(params.modules) - 1} needed for {len(params.modules)} modules"
        )
    if len(params.connector_turns_deg) != len(params.connector_lengths):
        raise ValueError("RobotParams.connector_turns_deg must have one entry per connector")
    for i, m in enumerate(params.modules):
        require_positive(f"modules[{i}].length", m.length)
        require_positive(f"modules[{i}].cable_offset", m.cable_offset)
        require_positive(f"modules[{i}].plate_radius", m.plate_radius)
        if m.cable_offset >= m.plate_radius:
            raise ValueError(
                f"modules[{i}].cable_offset = {m.cable_offset} m must be less than "
                f"plate_radius = {m.plate_radius} m"
            )
        if not 2 <= m.num_plates <= 20:
            raise ValueError(f"modules[{i}].num_plates = {m.num_plates}; allowed: 2 to 20")
        for field in ("cable_angles_deg", "spring_angles_deg"):
            angles = getattr(m, field)
            if len(angles) != 3:
                raise ValueError(f"modules[{i}].{field} must have 3 entries; got {len(angles)}")
            gaps = [
                abs((a - b + 180.0) % 360.0 - 180.0) for k, a in enumerate(angles) for b in angles[k + 1 :]
            ]
            if min(gaps) < 10.0:
                raise ValueError(
                    f"modules[{i}].{field} = {angles}; allowed: 3 directions at least 10 deg apart "
                    "(the paper's are 120 deg apart)"
                )
    for i, m in enumerate(params.modules):
        require_finite(f"modules[{i}]", dataclasses.asdict(m))
        require_positive(f"modules[{i}].plate_thickness", m.plate_thickness)
        require_positive(f"modules[{i}].plate_mass", m.plate_mass)
    require_finite("connector_turns_deg", params.connector_turns_deg)
    for i, d in enumerate(params.connector_lengths):
        if not math.isfinite(d) or d < 0:
            raise ValueError(f"connector_lengths[{i}] = {d} m; allowed: finite and >= 0")
    lim = params.limits
    if not 0 < lim.max_bending_deg <= 180:
        raise ValueError(f"limits.max_bending_deg = {lim.max_bending_deg}; allowed: (0, 180]")
    require_positive("limits.spring_travel", lim.spring_travel)
    if not 0 < lim.min_length < lim.max_length:
        raise ValueError(
            f"limits.min_length = {lim.min_length}, max_length = {lim.max_length}; "
            "allowed: 0 < min_length < max_length"
        )
    sliders = params.sliders
    require_positive("sliders.travel", sliders.travel, "m")
    if len(sliders.home_offsets) != 3 * len(params.modules):
        raise ValueError(
            f"sliders.home_offsets has {len(sliders.home_offsets)} entries; "
            f"allowed: {3 * len(params.modules)} (3 per module)"
        )
    require_finite("sliders.home_offsets", sliders.home_offsets)
    check(params.physical, "physical.")
    for name in TOOL_NAMES:
        mount = getattr(params.tools, name)
        for field in ("xyz", "rpy_deg"):
            values = getattr(mount, field)
            if len(values) != 3:
                raise ValueError(f"tools.{name}.{field} has {len(values)} entries; allowed: 3")
            require_finite(f"tools.{name}.{field}", values)


def require_positive(name: str, value: float, unit: str = "") -> None:
    """Raises ValueError naming ``name`` and its value unless it is a finite number > 0 [``unit``]."""
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} = {value}; allowed: a finite number > 0{' ' + unit if unit else ''}")


def require_nonnegative(name: str, value: float, unit: str = "") -> None:
    """Raises ValueError naming ``name`` and its value unless it is a finite number >= 0 [``unit``]."""
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} = {value}; allowed: >= 0{' ' + unit if unit else ''}")


def require_finite(name: str, value) -> None:
    """Raises ValueError naming ``name`` if ``value`` (a number, a list or a dict of them, nested) holds a
    NaN or an infinity."""
    if isinstance(value, dict):
        for key, v in value.items():
            require_finite(f"{name}.{key}", v)
    elif isinstance(value, list | tuple):
        for k, v in enumerate(value):
            require_finite(f"{name}[{k}]", v)
    elif isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{name} = {value}; allowed: a finite number")


def load_robot_params(path: str | Path) -> RobotParams:
    """Loads RobotParams from a YAML file; fields left out keep their defaults."""
    params = yaml_load_typed(schema=RobotParams, filename=str(path))
    validate_robot_params(params)
    return params
