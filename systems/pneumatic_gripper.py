"""The pneumatic gripper: the air valve closes or opens the jaws after a delay; a closing grasps the plug only
when the plug is within the jaws' capture."""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from ckm_drake.declared import param


@dataclasses.dataclass
class GripperParams:
    """The jaws and their valve (assumed: the paper gives no gripper data)."""

    delay: float = param(0.15, unit="s", range=(0.0, 2.0))
    """Valve switch to jaws closed or open [s]."""
    capture_lateral: float = param(4e-3, unit="m", range=(0.0, 0.02))
    """Largest offset of the plug's grasp point across the jaws' axis that a closing still centres [m]."""
    capture_axial: float = param(6e-3, unit="m", range=(0.0, 0.03))
    """Largest offset along the approach axis (the jaws' depth) [m]."""
    capture_angle_deg: float = param(8.0, unit="deg", range=(0.0, 45.0))
    """Largest angle between the plug's grasp frame and the jaws' that a closing still squares [deg]."""
    pad_stiffness: float = param(1.0, unit="N m/rad", range=(0.0, 10.0))
    """The rubber pads' stiffness against the held plug turning about its grasp point [N m/rad] (assumed:
    about 1.7 degrees under the 0.03 N m that binds a blade in its slot)..."""
    pad_damping: float = param(2e-3, unit="N m s/rad", range=(0.0, 0.01))
    """... and their damping [N m s/rad] (near critical for the plug's inertia)."""


class PneumaticGripper(LeafSystem):
    """Jaws that follow the ``valve`` after ``delay``; on closing they grasp the plug if its grasp frame is
    within the capture of the gripper frame, else the grasp is missed.

    .. pydrake_system::

        name: PneumaticGripper
        input_ports:
        - valve
        - body_poses
        output_ports:
        - closed
        - grasp
        - grasp_error

    ``valve``: 1 to close, 0 to open. ``body_poses``: the plant's (the truth: this is the physical world,
    not the controller). ``closed``: the jaws' state. ``grasp``: 1 while the jaws hold the plug (the runner
    switches the plant's grip on with it). ``grasp_error``: [lateral m, axial m, angle rad] of the
    plug in the jaws at the last closing, NaN before one.
    """

    def __init__(self, params: GripperParams, tip_body_index, X_BG: RigidTransform, plug_body_index,
                 X_PH: RigidTransform, period: float = 0.005):  # fmt: skip
        super().__init__()
        self._p = params
        self._tip, self._X_BG, self._plug, self._X_PH = tip_body_index, X_BG, plug_body_index, X_PH
        self._valve = self.DeclareVectorInputPort("valve", 1)
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        # [closed, grasp, switch time, target], and the last closing's error
        self._state = self.DeclareDiscreteState([0.0, 0.0, np.inf, 0.0])
        self._error = self.DeclareDiscreteState(np.full(3, np.nan))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort("closed", 1, lambda c, o: o.SetFromVector([self._get(c)[0]]))
        self.DeclareVectorOutputPort("grasp", 1, lambda c, o: o.SetFromVector([self._get(c)[1]]))
        self.DeclareStateOutputPort("grasp_error", self._error)

    def _get(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state).get_value()

    def jaw_error(self, poses) -> np.ndarray:
        """[lateral, axial, angle] of the plug's grasp frame H in the gripper frame G."""
        X_WG = poses[int(self._tip)] @ self._X_BG
        X_WH = poses[int(self._plug)] @ self._X_PH
        X_GH = X_WG.inverse() @ X_WH
        p = X_GH.translation()
        angle = X_GH.rotation().ToAngleAxis().angle()
        return np.array([np.hypot(p[0], p[1]), abs(p[2]), angle])

    def _update(self, context, discrete_state) -> None:
        closed, grasp, switch, target = self._get(context)
        t = context.get_time()
        command = 1.0 if self._valve.Eval(context)[0] > 0.5 else 0.0
        if command != target:  # the valve switched: the jaws follow after the delay
            switch, target = t + self._p.delay, command
        if t >= switch:
            switch = np.inf
            if target == 1.0 and closed == 0.0:
                error = self.jaw_error(self._poses.Eval(context))
                discrete_state.get_mutable_vector(self._error).SetFromVector(error)
                grasp = float(
                    error[0] <= self._p.capture_lateral
                    and error[1] <= self._p.capture_axial
                    and error[2] <= np.radians(self._p.capture_angle_deg)
                )
            elif target == 0.0:
                grasp = 0.0
            closed = target
        discrete_state.get_mutable_vector(self._state).SetFromVector([closed, grasp, switch, target])

    def start_closed(self, context) -> None:
        """The plug-in task's start: the jaws closed on the plug (its grip pose is where they hold it)."""
        context.get_mutable_discrete_state(self._state).SetFromVector([1.0, 1.0, np.inf, 1.0])
        context.get_mutable_discrete_state(self._error).SetFromVector(np.zeros(3))
