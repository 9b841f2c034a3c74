"""Plant state to tip pose and estimated bending coordinates."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from ckm_drake.plant import CkmPlant, bending_from_joint_angles


class CkmStateReader(LeafSystem):
    """Reads the simulated robot's state the way a perfect sensor would.

    .. pydrake_system::

        name: CkmStateReader
        input_ports:
        - plant_state
        output_ports:
        - X_WT
        - estimated_bending
        - slider_positions

    ``X_WT``: the tip plate's pose in the world (RigidTransform). ``estimated_bending``: the bending
    coordinates [1/m] whose constant-curvature cable lengths equal the jointed backbone's (theta_x = sum of
    the joints' y angles, theta_y = -sum of their x angles). ``slider_positions`` [m] (zeros if kinematic).
    """

    def __init__(self, ckm: CkmPlant):
        super().__init__()
        self._ckm = ckm
        plant = ckm.plant
        self._plant_context = plant.CreateDefaultContext()
        self._tip = plant.GetFrameByName("tip")
        self._bend_idx = ckm.bending_position_indices()
        self._slider_idx = ckm.slider_position_indices()
        self._nq = plant.num_positions()
        n_state = plant.num_positions() + plant.num_velocities()
        self._state = self.DeclareVectorInputPort("plant_state", n_state)
        self.DeclareAbstractOutputPort("X_WT", lambda: AbstractValue.Make(RigidTransform()), self._calc_tip)
        self.DeclareVectorOutputPort(
            "estimated_bending", BasicVector(2 * ckm.robot_params.num_modules), self._calc_bending
        )
        self.DeclareVectorOutputPort("slider_positions", BasicVector(9), self._calc_sliders)

    def _q(self, context) -> np.ndarray:
        return self._state.Eval(context)[: self._nq]

    def _calc_tip(self, context, output) -> None:
        plant = self._ckm.plant
        plant.SetPositions(self._plant_context, self._q(context))
        output.set_value(self._tip.CalcPoseInWorld(self._plant_context))

    def _calc_bending(self, context, output) -> None:
        robot = self._ckm.robot_params
        angles = self._q(context)[self._bend_idx].reshape(robot.num_modules, -1, 2)
        output.SetFromVector(bending_from_joint_angles(robot, angles))

    def _calc_sliders(self, context, output) -> None:
        q = self._q(context)
        output.SetFromVector(q[self._slider_idx] if len(self._slider_idx) else np.zeros(9))
