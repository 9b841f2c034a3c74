"""Forward kinematics of commanded arc parameters: the controller's own estimate of the tip pose."""

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from ckm_drake.kinematics import forward_kinematics
from ckm_drake.params import RobotParams


class ArcForwardKinematics(LeafSystem):
    """X_WT of the paper's 9 arc parameters (eq. 13).

    .. pydrake_system::

        name: ArcForwardKinematics
        input_ports:
        - arc_parameters
        output_ports:
        - X_WT
    """

    def __init__(self, robot: RobotParams):
        super().__init__()
        self._robot = robot
        self._arc = self.DeclareVectorInputPort("arc_parameters", 3 * robot.num_modules)
        self.DeclareAbstractOutputPort("X_WT", lambda: AbstractValue.Make(RigidTransform()), self._calc)

    def _calc(self, context, output) -> None:
        output.set_value(RigidTransform(forward_kinematics(self._robot, self._arc.Eval(context))))
