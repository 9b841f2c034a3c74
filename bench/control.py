"""Control benchmark: time per update of each control system and of the whole chain
(IBVS -> twist to base -> velocity kinematics -> cable mapper), eye-in-hand with 4 points.

Run: .venv/bin/python bench/control.py   (target: under 1 ms median for the chain)
"""

import numpy as np
from _timing import median_seconds
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from ckm_drake.kinematics import arc_to_bending_config, forward_kinematics
from ckm_drake.params import PAPER_START_Q, RobotParams
from ckm_drake.resolved_rates import Task
from ckm_drake.servo import CameraIntrinsics, FeatureMeasurement, Gain, IbvsLaw
from systems.arc_forward_kinematics import ArcForwardKinematics
from systems.cable_mapper import CableMapper
from systems.camera_twist_to_base import CameraTwistToBase
from systems.ibvs_servo import IbvsServo
from systems.velocity_kinematics import VelocityKinematics

ROBOT = RobotParams()
X_TC = RigidTransform([0.0, 0.0, 0.04])
PIXELS = np.array([[300.0, 220.0], [360.0, 225.0], [355.0, 280.0], [298.0, 275.0]])
DESIRED = np.array([[290.0, 210.0], [350.0, 210.0], [350.0, 270.0], [290.0, 270.0]]).reshape(-1)


def median_us(f, repeats: int = 2000) -> float:
    return median_seconds(f, repeats) * 1e06


def fresh(context):
    """Advances the time by 1 us so that no cached result is reused (each call computes)."""
    context.SetTime(context.get_time() + 1e-6)
    return context


def per_update(system, fix) -> float:
    context = system.CreateDefaultContext()
    fix(system, context)
    return median_us(lambda: system.EvalUniquePeriodicDiscreteUpdate(fresh(context)))


def main() -> None:
    u0 = arc_to_bending_config(ROBOT, PAPER_START_Q)
    X_WT = RigidTransform(forward_kinematics(ROBOT, PAPER_START_Q))
    law = IbvsLaw(CameraIntrinsics(), gain=Gain(1.0, 1.0))
    measurement = FeatureMeasurement(PIXELS, time=0.0, valid=True)

    def fix_ibvs(s, c):
        s.GetInputPort("features").FixValue(c, measurement)
        s.GetInputPort("desired_features").FixValue(c, DESIRED)
        s.GetInputPort("depths").FixValue(c, np.full(4, 0.5))

    def fix_vk(s, c):
        s.GetInputPort("task_velocity").FixValue(c, [0.01, 0.0, 0.0, 0.0, 0.0, 0.0])

    def fix_mapper(s, c):
        s.GetInputPort("arc_parameters").FixValue(c, PAPER_START_Q)

    twist = CameraTwistToBase(X_TC)
    twist_ctx = twist.CreateDefaultContext()
    twist.GetInputPort("V_C").FixValue(twist_ctx, np.ones(6) * 0.01)
    twist.GetInputPort("X_WT").FixValue(twist_ctx, X_WT)
    rows = [
        ("IBVS servo (4 points)", per_update(IbvsServo(law, 4), fix_ibvs)),
        ("camera twist to base", median_us(lambda: twist.GetOutputPort("V_WC").Eval(fresh(twist_ctx)))),
        (
            "velocity kinematics (geometric, 6 rows)",
            per_update(VelocityKinematics(ROBOT, u0, task=Task.GEOMETRIC, X_TE=X_TC.GetAsMatrix4()), fix_vk),
        ),
        ("cable mapper", per_update(CableMapper(ROBOT), fix_mapper)),
    ]

    builder = DiagramBuilder()
    ibvs = builder.AddNamedSystem("ibvs", IbvsServo(law, 4, period=0.01))
    to_base = builder.AddNamedSystem("to_base", CameraTwistToBase(X_TC))
    vk = builder.AddNamedSystem(
        "vk", VelocityKinematics(ROBOT, u0, task=Task.GEOMETRIC, X_TE=X_TC.GetAsMatrix4())
    )
    fk = builder.AddNamedSystem("fk", ArcForwardKinematics(ROBOT))
    mapper = builder.AddNamedSystem("mapper", CableMapper(ROBOT))
    builder.Connect(ibvs.GetOutputPort("V_C"), to_base.GetInputPort("V_C"))
    builder.Connect(vk.GetOutputPort("arc_parameters"), fk.get_input_port())
    builder.Connect(fk.get_output_port(), to_base.GetInputPort("X_WT"))
    builder.Connect(to_base.get_output_port(), vk.GetInputPort("task_velocity"))
    builder.Connect(vk.GetOutputPort("arc_parameters"), mapper.get_input_port())
    for name in ("features", "desired_features", "depths"):
        builder.ExportInput(ibvs.GetInputPort(name), name)
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    diagram.GetInputPort("features").FixValue(ctx, measurement)
    diagram.GetInputPort("desired_features").FixValue(ctx, DESIRED)
    diagram.GetInputPort("depths").FixValue(ctx, np.full(4, 0.5))
    chain = median_us(lambda: diagram.EvalUniquePeriodicDiscreteUpdate(fresh(ctx)))
    for name, us in rows:
        print(f"{name:42s} {us:8.1f} us median per update")
    print(f"{'whole chain (one update of every system)':42s} {chain:8.1f} us median (target < 1000 us)")


if __name__ == "__main__":
    main()
