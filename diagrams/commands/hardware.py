"""``ckm hardware check``: the bring-up check of a newly wired robot (``diagrams/hardware_check.py``)."""

import dataclasses
import sys

from diagrams.checks import check_camera_source, check_teensy_port, writable_dir
from diagrams.commands.common import emit, robot_or_default
from diagrams.options import add_json, add_robot, add_teensy, finite_number

HELP = "check a newly wired robot: the link, the faults, the camera, and with --move each slider"


def check(args) -> None:
    from diagrams.hardware_check import check_camera, check_homing, check_link, check_motion, table
    from diagrams.stations.session import hardware_session

    robot = robot_or_default(args)
    check_teensy_port(args.port)
    if args.camera is not None:
        check_camera_source(args.camera, "--camera")
        if args.camera.endswith(".mcap"):
            raise ValueError(f"--camera {args.camera}: a flight log is no live camera; allowed: a device "
                             "index, a stream URL, a video file or 'realsense'")  # fmt: skip
    out = writable_dir("--out", args.out)
    with hardware_session(args.port, args.camera or "", out, args.device, homing="none") as hardware:
        checks = check_link(hardware.link)
        if args.camera is not None:
            checks += check_camera(hardware.camera, args.fps)
        if args.move and all(c.ok for c in checks):
            checks += check_homing(hardware.link, args.parked)
        if args.move and all(c.ok for c in checks):
            checks += check_motion(hardware.link, robot.sliders)
    ok = all(c.ok for c in checks)
    payload = {
        "ok": ok,
        "checks": [dataclasses.asdict(c) for c in checks],
        "teensy_log": str(out / "teensy.log"),
    }
    emit(args, payload, table(checks) + ("\nall checks passed" if ok else ""))
    if not ok:
        sys.exit(1)


def register(sub) -> None:
    p = sub.add_parser("hardware", help="the robot's hardware", description="the robot's hardware")
    kinds = p.add_subparsers(dest="what", required=True, metavar="check")
    c = kinds.add_parser("check", help=HELP, description=HELP)
    add_teensy(c)
    c.add_argument("--camera", help="a camera to check too: a device index, a stream URL or 'realsense'")
    c.add_argument("--fps", type=finite_number(1.0, 240.0, "fps"), default=30.0, help="its rate (30)")
    c.add_argument(
        "--move", action="store_true",
        help="also home the tables on their switches and step each slider 1 mm out and back",
    )  # fmt: skip
    c.add_argument("--out", default="out/check", help="folder for the link's frame log (out/check)")
    add_robot(c)
    add_json(c, False)
    c.set_defaults(func=check)
