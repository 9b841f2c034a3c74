"""``ckm fk``, ``ckm ik`` and ``ckm cables``: the constant-curvature kinematics, in SI units."""

import numpy as np

from diagrams.commands.common import emit, robot_or_default
from diagrams.options import add_json, add_robot, floats

Q_HELP = "PHI1,KAPPA1,L1,PHI2,KAPPA2,L2,PHI3,KAPPA3,L3 in rad, 1/m, m"
NUMBER_LIST_OPTIONS = ("--q", "--target", "--axis")
"""Options that take a comma-separated list of numbers, which may start with a minus sign."""


def fk(args) -> None:
    from ckm_drake.kinematics import Coordinates, forward_kinematics
    from ckm_drake.limits import validate_config

    params = robot_or_default(args)
    q = floats(args.q, 3 * params.num_modules, "--q")
    validate_config(params, q, Coordinates.ARC)
    X = forward_kinematics(params, q, Coordinates.ARC)
    p, R = X[:3, 3], X[:3, :3]
    text = (
        "tip position [m]: "
        + " ".join(f"{v:.6f}" for v in p)
        + "\nrotation:\n"
        + "\n".join("  " + " ".join(f"{v:+.6f}" for v in row) for row in R)
    )
    emit(args, {"position": p.tolist(), "rotation": R.tolist()}, text)


def ik(args) -> None:
    from ckm_drake.kinematics import Coordinates, bending_to_arc_config, forward_kinematics
    from ckm_drake.resolved_rates import inverse_kinematics

    params = robot_or_default(args)
    target = floats(args.target, 3, "--target")
    axis = floats(args.axis, 3, "--axis") if args.axis else None
    if axis is not None and np.linalg.norm(axis) < 1e-9:
        raise ValueError(f"--axis {args.axis}: allowed: a non-zero direction")
    u = inverse_kinematics(params, target, tool_axis_target=axis)
    q = bending_to_arc_config(params, u)
    reached = forward_kinematics(params, q, Coordinates.ARC)[:3, 3]
    rows = "\n".join(
        f"  CKM{i + 1}: phi = {q[3 * i]:.6f} rad, kappa = {q[3 * i + 1]:.6f} 1/m, l = {q[3 * i + 2]:.4f} m"
        for i in range(params.num_modules)
    )
    text = f"arc parameters:\n{rows}\nreached [m]: " + " ".join(f"{v:.6f}" for v in reached)
    emit(args, {"q": q.tolist(), "reached": reached.tolist()}, text)


def cables(args) -> None:
    from ckm_drake.cables import robot_cable_lengths, slider_displacements
    from ckm_drake.kinematics import Coordinates, to_local
    from ckm_drake.limits import validate_config

    params = robot_or_default(args)
    q = floats(args.q, 3 * params.num_modules, "--q")
    validate_config(params, q, Coordinates.ARC)
    lengths = robot_cable_lengths(params, to_local(params, q, Coordinates.ARC))
    sliders = slider_displacements(params, lengths)
    text = "cable  length [m]  slider [m]\n" + "\n".join(
        f"C{i + 1:<5d}{lc:11.6f}{s:+12.6f}" for i, (lc, s) in enumerate(zip(lengths, sliders, strict=True))
    )
    emit(args, {"cable_lengths": lengths.tolist(), "slider_displacements": sliders.tolist()}, text)


def register(sub) -> None:
    for name, func, help_text, options in (
        ("fk", fk, "tip pose from the paper's arc parameters (eq. 13)", [("--q", Q_HELP)]),
        (
            "ik",
            ik,
            "arc parameters that reach a tip position (fixed backbone lengths)",
            [("--target", "X,Y,Z tip position in m")],
        ),
        ("cables", cables, "cable lengths and slider displacements (eq. 6-10)", [("--q", Q_HELP)]),
    ):
        p = sub.add_parser(name, help=help_text, description=help_text)
        add_json(p, False)
        add_robot(p)
        for option, option_help in options:
            p.add_argument(option, required=True, help=option_help)
        if name == "ik":
            p.add_argument("--axis", help="optional AX,AY,AZ direction of the tip's z axis")
        p.set_defaults(func=func)
