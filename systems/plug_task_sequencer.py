"""The eye-in-hand task sequencer: phases, align servo, stroke and valve (``ckm_drake.plug_task``)."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from ckm_drake.params import require_positive
from ckm_drake.plug_task import PlugTaskConfig, TaskState, camera_needed, initial_state, step
from ckm_drake.target_measurement import TargetMeasurement


class PlugTaskSequencer(LeafSystem):
    """Runs one step of the task every ``period`` and holds its outputs until the next.

    .. pydrake_system::

        name: PlugTaskSequencer
        input_ports:
        - target
        - X_WT
        output_ports:
        - V_C
        - valve
        - phase
        - feature_error
        - task_state
        - camera_enabled

    ``target``: the TargetTracker's measurement. ``X_WT``: the tip pose the robot estimates (from its
    sliders). ``V_C``: the camera's twist [v; omega] in the camera frame [m/s, rad/s]. ``valve``: 1 closes
    the gripper. ``phase``: the Phase number. ``feature_error``: [du, dv px, dZ m, axis angle, roll rad]
    in the align phase (NaN before). ``task_state``: the whole TaskState (phase, its start, the reason of
    a failure). ``camera_enabled``: 1 while a frame taken now may be used (``plug_task.camera_needed``),
    else 0: the camera's samplers and so the detector and the tracker rest.
    """

    def __init__(self, config: PlugTaskConfig, X_TC: RigidTransform, period: float, offset: float = 3e-4):
        super().__init__()
        require_positive("period", period, "s")
        self._config, self._X_TC = config, X_TC
        self._target = self.DeclareAbstractInputPort("target", AbstractValue.Make(TargetMeasurement()))
        self._X_WT = self.DeclareAbstractInputPort("X_WT", AbstractValue.Make(RigidTransform()))
        self._state = self.DeclareAbstractState(AbstractValue.Make(initial_state(config)))
        self._twist = self.DeclareDiscreteState(6)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, offset, self._update)
        self.DeclareStateOutputPort("V_C", self._twist)
        of_state = {self.abstract_state_ticket(self._state)}  # no feedthrough: the estimate takes the valve
        self.DeclareVectorOutputPort(
            "valve",
            1,
            lambda c, o: o.SetFromVector([self.task_state(c).valve]),
            prerequisites_of_calc=of_state,
        )
        self.DeclareVectorOutputPort(
            "phase",
            1,
            lambda c, o: o.SetFromVector([int(self.task_state(c).phase)]),
            prerequisites_of_calc=of_state,
        )
        self.DeclareVectorOutputPort(
            "feature_error",
            5,
            lambda c, o: o.SetFromVector(self.task_state(c).error),
            prerequisites_of_calc=of_state,
        )
        self.DeclareStateOutputPort("task_state", self._state)
        self.DeclareVectorOutputPort(
            "camera_enabled",
            1,
            lambda c, o: o.SetFromVector([float(camera_needed(config, self.task_state(c), c.get_time()))]),
            prerequisites_of_calc={self.time_ticket(), self.abstract_state_ticket(self._state)},
        )

    def task_state(self, context) -> TaskState:
        return context.get_abstract_state(self._state).get_value()

    def _update(self, context, state) -> None:
        X_WC = (self._X_WT.Eval(context) @ self._X_TC).GetAsMatrix4()
        new, twist = step(
            self._config, self.task_state(context), context.get_time(), self._target.Eval(context), X_WC
        )
        state.get_mutable_abstract_state(self._state).set_value(new)
        state.get_mutable_discrete_state(self._twist).SetFromVector(np.asarray(twist, float))
