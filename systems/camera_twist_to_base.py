"""Eye-in-hand: the camera twist carried to the robot base frame (paper eq. 32-34)."""

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from ckm_drake.servo import camera_twist_in_base


class CameraTwistToBase(LeafSystem):
    """V_WC from V_C and the tip pose, with the hand-eye transform X_TC fixed at construction.

    .. pydrake_system::

        name: CameraTwistToBase
        input_ports:
        - V_C
        - X_WT
        output_ports:
        - V_WC

    ``V_C``: [v; omega] in the camera frame. ``X_WT``: the tip pose (RigidTransform; from forward kinematics
    of the commanded arc parameters, as on the robot). ``V_WC``: the camera's twist in W, at the camera's
    origin (``reference="camera"``) or at W's origin as in eq. 34 (``reference="base_origin"``).
    """

    def __init__(self, X_TC: RigidTransform, reference: str = "camera"):
        super().__init__()
        if reference not in ("camera", "base_origin"):
            raise ValueError(f"reference = {reference!r}; allowed: 'camera', 'base_origin'")
        self._X_TC = X_TC
        self._reference = reference
        self._V_C = self.DeclareVectorInputPort("V_C", 6)
        self._X_WT = self.DeclareAbstractInputPort("X_WT", AbstractValue.Make(RigidTransform()))
        self.DeclareVectorOutputPort("V_WC", BasicVector(6), self._calc)

    def _calc(self, context, output) -> None:
        X_WC = self._X_WT.Eval(context) @ self._X_TC
        output.SetFromVector(
            camera_twist_in_base(self._V_C.Eval(context), X_WC.GetAsMatrix4(), self._reference)
        )
