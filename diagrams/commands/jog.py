"""``ckm jog``: move the robot by hand with Meshcat sliders, through the experiments' limits
(``diagrams/jog.py``)."""

from diagrams.checks import check_teensy_port, writable_dir
from diagrams.commands.common import emit, robot_or_default
from diagrams.commands.show import check_free_port
from diagrams.options import add_json, add_robot, add_teensy, finite_number, integer

HELP = "move the robot by hand: Meshcat sliders for each module's bending or each slider"


def run(args) -> None:
    from diagrams.jog import run_jog
    from diagrams.runner import new_meshcat
    from diagrams.stations.session import hardware_session

    robot = robot_or_default(args)
    check_teensy_port(args.port)
    if args.meshcat_port is not None:
        check_free_port(args.meshcat_port)
    out = writable_dir("--out", args.out)
    meshcat = new_meshcat(True, port=args.meshcat_port)
    homing = "parked" if args.parked else "switches"
    with hardware_session(args.port, "", out, args.device, homing=homing) as hardware:
        result = run_jog(robot, hardware, args.by, meshcat, args.duration)
    text = (
        f"jogged by {args.by} for {result['seconds']:.1f} s; the sliders left at "
        + ", ".join(f"{1000 * v:.2f}" for v in result["slider_status_m"])
        + " mm; the robot disabled"
    )
    emit(args, result, text)


def register(sub) -> None:
    p = sub.add_parser("jog", help=HELP, description=HELP)
    add_teensy(p)
    p.add_argument("--by", choices=["bending", "slider"], default="bending", help="what the sliders set")
    p.add_argument("--duration", type=finite_number(0.0, 86400.0, "s", open_lo=True),
                   help="end after this many seconds (default: Ctrl-C)")  # fmt: skip
    p.add_argument("--meshcat-port", dest="meshcat_port", type=integer(1024, 65535),
                   help="Meshcat port, 1024-65535 (default: from 7000)")  # fmt: skip
    p.add_argument("--out", default="out/jog", help="folder for the link's frame log (out/jog)")
    add_robot(p)
    add_json(p, False)
    p.set_defaults(func=run)
