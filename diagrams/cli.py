"""The ``ckm`` command line: kinematics queries and the experiments, in SI units.

Every subcommand has ``--help``; most have ``--json`` (machine-readable output on stdout). Every input is
checked before any work starts; a bad one gets exit status 2 and one line on stderr naming the option or
field, the bad value and the allowed range (with ``--json`` also a JSON error object on stdout). SIGINT,
SIGTERM and SIGHUP end a run the same way: results written, workers stopped, the robot disabled; exit
128 + signal.
"""

import argparse
import json
import os
import signal
import sys

from diagrams.commands import (
    calibrate,
    campaign,
    config,
    demo,
    detector,
    experiment,
    hardware,
    jog,
    kinematics,
    replay,
    show,
    teensy,
)
from diagrams.signals import Stopped, install_stop_handlers, stop_in

COMMANDS = (
    kinematics,
    experiment,
    campaign,
    demo,
    config,
    show,
    teensy,
    detector,
    replay,
    calibrate,
    jog,
    hardware,
)
NUMBER_LIST_OPTIONS = kinematics.NUMBER_LIST_OPTIONS + teensy.NUMBER_LIST_OPTIONS


class _Parser(argparse.ArgumentParser):
    """argparse's errors as a ValueError: one line, exit 2, JSON too where asked for."""

    def error(self, message: str):
        raise ValueError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="ckm", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for command in COMMANDS:
        command.register(sub)
    return parser


def _join_number_lists(argv: list[str]) -> list[str]:
    """``--q -1,0,...`` as ``--q=-1,0,...``: argparse takes a value that starts with '-' for an option."""
    out, k = [], 0
    while k < len(argv):
        if argv[k] in NUMBER_LIST_OPTIONS and k + 1 < len(argv) and argv[k + 1][:1] == "-":
            out.append(f"{argv[k]}={argv[k + 1]}")
            k += 2
        else:
            out.append(argv[k])
            k += 1
    return out


def _fail(argv: list[str], command: str, message: str, status: int = 2, kind: str = "error") -> int:
    message = " ".join(message.split())
    print(f"ckm{' ' + command if command else ''}: {kind}: {message}", file=sys.stderr)
    if any(a == "--json" or a.startswith("--json=") for a in argv):
        print(json.dumps({"error": message, "kind": kind, "command": command, "exit_status": status}))
    return status


def _stopped(argv: list[str], command: str, stop: Stopped) -> int:
    message = f"stopped by {stop}; finished results were written"
    return _fail(argv, command, message, 128 + stop.signum, "stopped")


def main(argv: list[str] | None = None) -> int:
    argv = _join_number_lists(list(sys.argv[1:] if argv is None else argv))
    command = next((a for a in argv if not a.startswith("-")), "")
    install_stop_handlers()
    try:
        args = build_parser().parse_args(argv)
        command = args.command
        args.func(args)
    except SystemExit as e:  # --help
        return int(e.code or 0)
    except KeyboardInterrupt as e:  # a stop signal, Ctrl-C, or a signal an extension turned into one (Ray)
        return _stopped(argv, command, stop_in(e) or Stopped(signal.SIGINT))
    except Exception as e:  # noqa: BLE001 - every error is one line; CKM_TRACEBACK=1 shows where it came from
        if (stopped := stop_in(e)) is not None:
            return _stopped(argv, command, stopped)
        if os.environ.get("CKM_TRACEBACK"):
            raise
        from ckm_drake.arc import UnreachableError
        from hardware_interface.teensy_link import LinkError

        if isinstance(e, ValueError | UnreachableError):
            return _fail(argv, command, str(e))
        from ckm_drake.robot_calibration import RobotCalibrationError

        if isinstance(e, LinkError | RobotCalibrationError):  # the robot, its link or its views: no hint
            return _fail(argv, command, str(e), 1, "failed")
        if isinstance(e, OSError):
            return _fail(argv, command, f"{e.strerror or e}{': ' + str(e.filename) if e.filename else ''}", 1)
        return _fail(argv, command, f"{type(e).__name__}: {e} (CKM_TRACEBACK=1 shows where)", 1, "failed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
