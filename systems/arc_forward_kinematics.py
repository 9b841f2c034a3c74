"""Forward kinematics of commanded coordinates: the controller's own estimate of the tip pose (the kinematic
station's ``robot.X_WT``)."""

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from ckm_drake.kinematics import Coordinates, forward_kinematics
from ckm_drake.params import RobotParams


class ArcForwardKinematics(LeafSystem):
    """X_WT of the paper's 9 arc parameters (eq. 13), or of the 6 bending coordinates with the lengths fixed.

    .. pydrake_system::

        name: ArcForwardKinematics
        input_ports:
        - arc_parameters (or bending)
        output_ports:
        - X_WT
    """

    def __init__(self, robot: RobotParams, coords: Coordinates = Coordinates.ARC):
        super().__init__()
        self._robot, self._coords = robot, coords
        if coords is Coordinates.ARC:
            self._q = self.DeclareVectorInputPort("arc_parameters", 3 * robot.num_modules)
        else:
            self._q = self.DeclareVectorInputPort("bending", 2 * robot.num_modules)
        self.DeclareAbstractOutputPort("X_WT", lambda: AbstractValue.Make(RigidTransform()), self._calc)

    def _calc(self, context, output) -> None:
        output.set_value(RigidTransform(forward_kinematics(self._robot, self._q.Eval(context), self._coords)))
