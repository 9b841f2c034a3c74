"""Kinematic mode: bending coordinates to the plant's joint positions."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ckm_drake.plant import CkmPlant, bending_joint_angles


class BendingToJointPositions(LeafSystem):
    """Shares each module's bending equally among its universal joints (what the cables command).

    .. pydrake_system::

        name: BendingToJointPositions
        input_ports:
        - bending
        output_ports:
        - positions

    ``bending``: u = kappa_i (cos phi_i, sin phi_i) per module [1/m]. ``positions``: the plant's q [rad, m],
    sliders (if any) at home.
    """

    def __init__(self, ckm: CkmPlant):
        super().__init__()
        self._robot = ckm.robot_params
        self._indices = ckm.bending_position_indices()
        self._nq = ckm.plant.num_positions()
        self._bending = self.DeclareVectorInputPort("bending", 2 * self._robot.num_modules)
        self.DeclareVectorOutputPort("positions", BasicVector(self._nq), self._calc)

    def _calc(self, context, output) -> None:
        q = np.zeros(self._nq)
        q[self._indices] = bending_joint_angles(self._robot, self._bending.Eval(context)).reshape(-1)
        output.SetFromVector(q)
