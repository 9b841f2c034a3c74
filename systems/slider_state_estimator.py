"""Measured slider positions to the bending they command and the tip pose of that bending."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from ckm_drake.cables import module_bending_from_cables
from ckm_drake.kinematics import Coordinates, forward_kinematics
from ckm_drake.params import RobotParams


class SliderStateEstimator(LeafSystem):
    """Inverts the cable map (paper eq. 6-10) for the robot's state as its sliders say it is.

    .. pydrake_system::

        name: SliderStateEstimator
        input_ports:
        - slider_status
        output_ports:
        - estimated_bending
        - X_WT

    ``slider_status`` [m] (9): s = l0 - l_C. ``estimated_bending`` [1/m] (6): the constant-curvature
    bending whose cable lengths those are (the backbone length is taken as fixed), with s taken from the
    robot's slider home (``RobotParams.sliders``). ``X_WT``: its tip pose. Both outputs depend on the
    input directly. This is all the robot knows of itself, on the hardware and in simulation alike;
    gravity sag and the cables' stretch show only in the camera.
    """

    def __init__(self, robot: RobotParams):
        super().__init__()
        self._robot = robot
        self._home = robot.sliders.home
        self._sliders = self.DeclareVectorInputPort("slider_status", 9)
        self.DeclareVectorOutputPort(
            "estimated_bending", BasicVector(2 * robot.num_modules), self._calc_bending
        )
        self.DeclareAbstractOutputPort("X_WT", lambda: AbstractValue.Make(RigidTransform()), self._calc_pose)

    def bending(self, context) -> np.ndarray:
        s = self._sliders.Eval(context) - self._home
        u = []
        for i, module in enumerate(self._robot.modules):
            tx, ty, _ = module_bending_from_cables(module, module.length - s[3 * i : 3 * i + 3])
            u += [tx / module.length, ty / module.length]
        return np.array(u)

    def _calc_bending(self, context, output) -> None:
        output.SetFromVector(self.bending(context))

    def _calc_pose(self, context, output) -> None:
        output.set_value(
            RigidTransform(forward_kinematics(self._robot, self.bending(context), Coordinates.BENDING))
        )
