"""Measured slider positions to the bending they hold and the tip pose: the robot's estimate of itself."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from ckm_drake import equilibrium
from ckm_drake.cables import module_bending_from_cables
from ckm_drake.kinematics import Coordinates, forward_kinematics
from ckm_drake.params import RobotParams
from ckm_drake.plant import bending_from_joint_angles

ESTIMATES = ("equilibrium", "constant_curvature")


class SliderStateEstimator(LeafSystem):
    """The robot's state as its sliders say it is.

    .. pydrake_system::

        name: SliderStateEstimator
        input_ports:
        - slider_status
        - held_mass (optional)
        output_ports:
        - estimated_bending
        - X_WT

    ``slider_status`` [m] (9). With ``estimate`` 'equilibrium' (the default): the static equilibrium of
    the jointed model under gravity at those slider positions (``ckm_drake/equilibrium.py``: springs,
    cables that pull only when stretched, the plates', crosses' and payload's masses, all from the robot
    description's ``physical`` values); ``estimated_bending`` [1/m] (6) is its joints' bending, ``X_WT``
    its tip pose. ``held_mass`` [kg] (1; unconnected: 0) is what the gripper holds, at its grasp point
    (the equilibrium only). With 'constant_curvature': the paper's cable map inverted (eq. 6-10, the
    backbone length fixed) and its constant-curvature tip pose: no gravity, no stretch. Both outputs
    depend on the inputs directly and share one solve (a cache entry).
    """

    def __init__(self, robot: RobotParams, estimate: str = "equilibrium"):
        super().__init__()
        if estimate not in ESTIMATES:
            raise ValueError(f"estimate = {estimate!r}; allowed: {', '.join(map(repr, ESTIMATES))}")
        self._robot = robot
        self._home = robot.sliders.home
        self._model = equilibrium.static_model(robot) if estimate == "equilibrium" else None
        self._sliders = self.DeclareVectorInputPort("slider_status", 9)
        self._held = self.DeclareVectorInputPort("held_mass", 1)
        self._solution = self.DeclareCacheEntry(
            "estimate",
            ValueProducer(allocate=lambda: AbstractValue.Make([None]), calc=self._solve),
            {
                self.input_port_ticket(self._sliders.get_index()),
                self.input_port_ticket(self._held.get_index()),
            },
        )
        self.DeclareVectorOutputPort(
            "estimated_bending", BasicVector(2 * robot.num_modules), self._calc_bending
        )
        self.DeclareAbstractOutputPort("X_WT", lambda: AbstractValue.Make(RigidTransform()), self._calc_pose)

    def _solve(self, context, value) -> None:
        sliders = self._sliders.Eval(context)
        if self._model is None:
            s = sliders - self._home
            u = []
            for i, module in enumerate(self._robot.modules):
                tx, ty, _ = module_bending_from_cables(module, module.length - s[3 * i : 3 * i + 3])
                u += [tx / module.length, ty / module.length]
            u = np.array(u)
            value.set_value([(u, forward_kinematics(self._robot, u, Coordinates.BENDING))])
            return
        held = float(self._held.Eval(context)[0]) if self._held.HasValue(context) else 0.0
        # from straight: 0.2 ms, the same answer every time
        eq = equilibrium.solve(self._model, sliders, held_mass=held)
        angles = equilibrium.joint_angles(self._robot, eq.q)
        value.set_value([(bending_from_joint_angles(self._robot, angles), eq.X_WT)])

    def bending(self, context) -> np.ndarray:
        return self._solution.Eval(context)[0][0]

    def _calc_bending(self, context, output) -> None:
        output.SetFromVector(self.bending(context))

    def _calc_pose(self, context, output) -> None:
        output.set_value(RigidTransform(self._solution.Eval(context)[0][1]))
