"""``ckm show``: the robot in Meshcat (localhost) with sliders for each module's bending or the sliders."""

from diagrams.checks import writable_file
from diagrams.commands.common import emit, robot_or_default
from diagrams.options import add_json, add_robot, finite_number, integer

HELP = "the robot in Meshcat (localhost) with sliders for bending or the sliders"


def run(args) -> None:
    from diagrams.show import run_show

    params = robot_or_default(args)
    if args.record is not None:
        writable_file("--record", args.record)
    if args.port is not None:
        check_free_port(args.port)
    result = run_show(params, args.mode, args.duration, args.record, args.port)
    emit(args, result, f"showed {args.mode} mode for {result['simulated_s']:.2f} s")


def check_free_port(port: int) -> None:
    """``--port``: refused where something on this machine listens there already."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError as e:
            raise ValueError(
                f"--port {port}: in use ({e.strerror}); allowed: a free port 1024-65535"
            ) from None


def register(sub) -> None:
    p = sub.add_parser("show", help=HELP, description=HELP)
    add_json(p, False)
    add_robot(p)
    p.add_argument("--mode", choices=["kinematic", "tendon"], default="kinematic")
    p.add_argument(
        "--duration",
        type=finite_number(0.0, 86400.0, "s", open_lo=True),
        help="end after this many simulated seconds (default: until Ctrl-C)",
    )
    p.add_argument("--record", help="save a self-contained HTML recording here, e.g. out/show.html")
    p.add_argument("--port", type=integer(1024, 65535), help="Meshcat port, 1024-65535 (default: from 7000)")
    p.set_defaults(func=run)
