"""Every setting of the velocity-kinematics experiment (section 3.2), loaded from YAML and checked first."""

import dataclasses

from ckm_drake import declared
from ckm_drake.declared import param
from ckm_drake.params import RobotParams, validate_robot_params


@dataclasses.dataclass
class VelocityScenario:
    """The robot and the integration of the paper's 20 mm/s tip runs."""

    robot: RobotParams = dataclasses.field(default_factory=RobotParams)
    dt: float = param(1e-3, unit="s", range=(1e-05, 0.1))
    """Integration step [s]."""
    duration: float = param(
        4.0, unit="s", range=(0.001, 60.0), note="the reference leaves the workspace after that"
    )
    """Length of each run [s]; the paper's Table 3 covers 4 s."""


def validate_scenario(s: VelocityScenario) -> None:
    validate_robot_params(s.robot)
    declared.check(s)
    if s.dt >= s.duration:
        raise ValueError(f"dt = {s.dt}; allowed: shorter than duration ({s.duration} s)")
