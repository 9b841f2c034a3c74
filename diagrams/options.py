"""The command line's value types and the options that several commands share, each declared once.

A type raises ``argparse.ArgumentTypeError`` naming the bad value and what is allowed; argparse adds the
option's name, and ``diagrams.cli`` prints it as one line with exit status 2.
"""

import argparse
import math
from collections.abc import Callable

import numpy as np


def finite_number(lo: float = -math.inf, hi: float = math.inf, unit: str = "", *, open_lo: bool = False):
    """A finite number in [lo, hi] (``open_lo``: lo itself excluded)."""
    suffix = f" {unit}" if unit else ""

    def allowed() -> str:
        if math.isinf(lo) and math.isinf(hi):
            return "a finite number"
        if math.isinf(hi):
            return f"{'>' if open_lo else '>='} {lo:g}{suffix}"
        return f"{lo:g} to {hi:g}{suffix}" if not open_lo else f"> {lo:g} and up to {hi:g}{suffix}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number; allowed: {allowed()}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text}; allowed: a finite number")
        if value < lo or value > hi or (open_lo and value == lo):
            raise argparse.ArgumentTypeError(f"{text}; allowed: {allowed()}")
        return value

    parse.__name__ = "number"
    return parse


probability = finite_number(0.0, 1.0, "(a probability)")


def integer(lo: int, hi: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer; allowed: {lo}-{hi}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{text}; allowed: {lo}-{hi}")
        return value

    parse.__name__ = "integer"
    return parse


def input_size(text: str) -> int:
    value = integer(64, 1280)(text)
    if value % 32:
        raise argparse.ArgumentTypeError(f"{text}; allowed: a multiple of 32 in 64-1280")
    return value


def floats(text: str, count: int, name: str) -> np.ndarray:
    """``count`` comma-separated finite numbers."""
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError as e:
        raise ValueError(f"{name} {text!r}: expected {count} comma-separated numbers") from e
    if len(values) != count:
        raise ValueError(f"{name}: expected {count} comma-separated numbers; got {len(values)}")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{name} {text}: allowed: finite numbers (no nan or inf)")
    return values


SEED = integer(0, 2**31 - 1000)
JOBS = integer(1, 64)


def add_json(parser: argparse.ArgumentParser, to_file: bool) -> None:
    """``--json``: machine-readable output on stdout, or (``to_file``) also written to FILE."""
    if to_file:
        parser.add_argument(
            "--json",
            nargs="?",
            const=True,
            default=False,
            metavar="FILE",
            help="machine-readable output: on stdout, or written to FILE (a regular file)",
        )
    else:
        parser.add_argument("--json", action="store_true", help="machine-readable output on stdout")


def add_robot(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", help="robot parameters YAML (default: the paper's robot)")


def add_out(parser: argparse.ArgumentParser, default: str | None = "out", what: str = "the results") -> None:
    if default is None:
        parser.add_argument("--out", required=True, help=f"folder for {what}")
    else:
        parser.add_argument("--out", default=default, help=f"folder for {what} (default: {default})")


def add_jobs(parser: argparse.ArgumentParser, unit: str) -> None:
    parser.add_argument(
        "--jobs", type=JOBS, default=2, help=f"{unit}s in parallel processes, 1-64 (default 2)"
    )


def add_scenario(parser: argparse.ArgumentParser, defaults_text: str) -> None:
    parser.add_argument(
        "--scenario", help=f"scenario YAML (default: {defaults_text}; `ckm config` prints them)"
    )
    parser.add_argument("--scenario-text", dest="scenario_text", help="YAML overriding scenario fields")


def add_teensy(parser: argparse.ArgumentParser) -> None:
    """``--port PATH|emulator`` and ``--device``, for a command that opens the Teensy itself (check it
    with ``checks.check_teensy_port``)."""
    parser.add_argument("--port", required=True, help="the Teensy's serial port, or 'emulator' for a dry run")
    parser.add_argument(
        "--device", choices=["python", "firmware"], default="python",
        help="with --port emulator: the Python emulator or the firmware's PC build",
    )  # fmt: skip
    parser.add_argument(
        "--parked", action="store_true",
        help="the tables stand at home: zero them there instead of homing them on their end-stop switches",
    )  # fmt: skip


def add_station(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--hardware",
        action="store_true",
        help="run on the robot (the wall clock): station.backend 'robot', or 'emulator' with --port emulator",
    )
    parser.add_argument(
        "--port", help="with --hardware: the Teensy's serial port, or 'emulator' for a dry run"
    )
    parser.add_argument(
        "--camera", help="with --hardware: a device index, a video file, a stream URL or 'realsense'"
    )
    parser.add_argument(
        "--plant-robot", dest="plant_robot",
        help="in simulation: the simulated robot's YAML (plant.robot_file), unlike the model's (--robot)",
    )  # fmt: skip


def add_log(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--log",
        nargs="?",
        const="png",
        choices=["png", "jpeg"],
        help="write each trial's flight log, OUT/TAG.mcap (colour png, lossless: the default, or jpeg); "
        "on by default with --hardware",
    )
    group.add_argument("--no-log", dest="log", action="store_const", const="", help="no flight log")
