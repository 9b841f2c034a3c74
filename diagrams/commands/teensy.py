"""``ckm emulate-teensy``: a Teensy emulator on a pty (the Python one, or the firmware's core built for the
PC); prints the path to open."""

import os
import sys
from pathlib import Path

from diagrams.checks import writable_dir
from diagrams.options import finite_number, floats, integer, probability

HELP = "a Teensy emulator on a pty; prints the path to open"
NUMBER_LIST_OPTIONS = ("--tables-at",)
"""Options whose value may start with a minus sign (``diagrams.cli`` joins them to it)."""
TABLES = (-0.033, 0.030)
"""Where a simulated table may stand at power-up [m]: on its switch (closed at -32 mm,
``EmulatorConfig.home_offset``) to the far end of the travel."""


def tables_at(text: str | None) -> list[float]:
    if text is None:
        return [0.0] * 9
    values = floats(text, 9, "--tables-at")
    for k, v in enumerate(values, 1):
        if not TABLES[0] <= v <= TABLES[1]:
            raise ValueError(f"--tables-at: table {k} at {v:g} m; allowed: {TABLES[0]:g} to {TABLES[1]:g} m")
    return [float(v) for v in values]


DAY = 86400.0


def run(args) -> None:
    args.tables_at = tables_at(args.tables_at)
    link = Path(args.link)
    if link.exists() or link.is_symlink():
        target = os.readlink(link) if link.is_symlink() else None
        if target is None or not target.startswith("/dev/pts/"):
            raise ValueError(
                f"--link {args.link}: exists and is not an emulator's link to a pty; allowed: a free path"
            )
    writable_dir("--link's folder", link.parent if str(link.parent) else ".")
    if args.device == "firmware":
        _exec_firmware(args)
    from hardware_interface.emulator_process import serve
    from hardware_interface.teensy_emulator import EmulatorConfig

    config = EmulatorConfig(
        drop_probability=args.drop, corrupt_probability=args.corrupt, reply_delay=args.delay,
        tables_at=tuple(args.tables_at), dead_switch=args.dead_switch,
    )  # fmt: skip
    serve(args.link, config, args.duration, args.unplug_at, args.parent_pid)


def _exec_firmware(args) -> None:
    """Replaces this process with the firmware core's PC build behind a pty (built first if need be)."""
    from diagrams.firmware import firmware_device

    binary = firmware_device()
    argv = [str(binary), "--link", args.link]
    for option, value in (
        ("--duration", args.duration),
        ("--drop", args.drop),
        ("--corrupt", args.corrupt),
        ("--delay", args.delay),
        ("--unplug-at", args.unplug_at),
        ("--parent-pid", args.parent_pid),
        ("--tables-at", ",".join(repr(float(x)) for x in args.tables_at)),
        ("--dead-switch", args.dead_switch),
    ):
        if value is not None:
            argv += [option, str(value)]
    sys.stdout.flush()
    os.execv(binary, argv)


def register(sub) -> None:
    p = sub.add_parser("emulate-teensy", help=HELP, description=HELP)
    p.add_argument(
        "--link", default="/tmp/ckm-teensy", help="symlink to the live pty (default /tmp/ckm-teensy)"
    )
    p.add_argument(
        "--duration",
        type=finite_number(0.0, DAY, "s", open_lo=True),
        help="stop after this many seconds (default: until Ctrl-C)",
    )
    p.add_argument("--drop", type=probability, default=0.0, help="probability of dropping an incoming frame")
    p.add_argument(
        "--corrupt", type=probability, default=0.0, help="probability of corrupting an outgoing frame"
    )
    p.add_argument(
        "--delay",
        type=finite_number(0.0, 1.0, "s"),
        default=0.0,
        help="extra delay of every reply, 0-1 s (the link waits 0.1 s for a reply)",
    )
    p.add_argument(
        "--unplug-at",
        dest="unplug_at",
        type=finite_number(0.0, DAY, "s", open_lo=True),
        help="unplug (close the pty) after this many s",
    )
    p.add_argument(
        "--parent-pid", dest="parent_pid", type=integer(1, 2**22), help="exit when this process has exited"
    )
    p.add_argument(
        "--tables-at", dest="tables_at",
        help="the simulated tables' positions at power-up: 9 comma-separated metres from home, each "
        "-0.033 to 0.03 (default: all at home)",
    )  # fmt: skip
    p.add_argument(
        "--dead-switch", dest="dead_switch", type=integer(0, 9), default=0,
        help="a slider (1-9) whose simulated end-stop switch never closes; 0 none (default)",
    )  # fmt: skip
    p.add_argument(
        "--device",
        choices=["python", "firmware"],
        default="python",
        help="the Python emulator, or the firmware's C++ core built for the PC (make -C firmware host)",
    )
    p.set_defaults(func=run)
