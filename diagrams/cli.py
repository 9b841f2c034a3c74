"""The ``ckm`` command line: kinematics queries and the experiments, in SI units.

Every subcommand has ``--help`` and ``--json`` (machine-readable output on stdout); errors go to
stderr with exit status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
from collections.abc import Callable

import numpy as np

from ckm_drake.arc import UnreachableError
from ckm_drake.cables import robot_cable_lengths, slider_displacements
from ckm_drake.kinematics import Coordinates, bending_to_arc_config, forward_kinematics, to_local
from ckm_drake.limits import validate_config
from ckm_drake.params import RobotParams, load_robot_params
from ckm_drake.resolved_rates import inverse_kinematics


class CliError(Exception):
    """A user error: printed to stderr without a traceback."""


def _floats(text: str, count: int, name: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError as e:
        raise CliError(f"{name}: expected {count} comma-separated numbers; got {text!r}") from e
    if len(values) != count:
        raise CliError(f"{name}: expected {count} comma-separated numbers; got {len(values)}")
    return values


def _params(args) -> RobotParams:
    return load_robot_params(args.robot) if args.robot else RobotParams()


def _emit(args, payload: dict, text: str) -> None:
    print(json.dumps(payload) if args.json else text)


def cmd_fk(args) -> None:
    params = _params(args)
    q = _floats(args.q, 3 * params.num_modules, "--q")
    validate_config(params, q, Coordinates.ARC)
    X = forward_kinematics(params, q, Coordinates.ARC)
    p, R = X[:3, 3], X[:3, :3]
    text = (
        "tip position [m]: "
        + " ".join(f"{v:.6f}" for v in p)
        + "\nrotation:\n"
        + "\n".join("  " + " ".join(f"{v:+.6f}" for v in row) for row in R)
    )
    _emit(args, {"position": p.tolist(), "rotation": R.tolist()}, text)


def cmd_ik(args) -> None:
    params = _params(args)
    target = _floats(args.target, 3, "--target")
    axis = _floats(args.axis, 3, "--axis") if args.axis else None
    u = inverse_kinematics(params, target, tool_axis_target=axis)
    q = bending_to_arc_config(params, u)
    reached = forward_kinematics(params, q, Coordinates.ARC)[:3, 3]
    rows = "\n".join(
        f"  CKM{i + 1}: phi = {q[3 * i]:.6f} rad, kappa = {q[3 * i + 1]:.6f} 1/m, l = {q[3 * i + 2]:.4f} m"
        for i in range(params.num_modules)
    )
    text = f"arc parameters:\n{rows}\nreached [m]: " + " ".join(f"{v:.6f}" for v in reached)
    _emit(args, {"q": q.tolist(), "reached": reached.tolist()}, text)


def cmd_cables(args) -> None:
    params = _params(args)
    q = _floats(args.q, 3 * params.num_modules, "--q")
    validate_config(params, q, Coordinates.ARC)
    lengths = robot_cable_lengths(params, to_local(params, q, Coordinates.ARC))
    sliders = slider_displacements(params, lengths)
    text = "cable  length [m]  slider [m]\n" + "\n".join(
        f"C{i + 1:<5d}{lc:11.6f}{s:+12.6f}" for i, (lc, s) in enumerate(zip(lengths, sliders, strict=True))
    )
    _emit(args, {"cable_lengths": lengths.tolist(), "slider_displacements": sliders.tolist()}, text)


def cmd_velocity(args) -> None:
    from diagrams.velocity_report import run_report

    payload, text = run_report(_params(args), out_dir=args.out, dt=args.dt, duration=args.duration)
    _emit(args, payload, text)


def cmd_show(args) -> None:
    from diagrams.show import run_show

    if args.duration is not None and not args.duration > 0:
        raise CliError(f"--duration = {args.duration}; allowed: > 0 s")
    result = run_show(_params(args), args.mode, args.duration, args.record, args.port)
    _emit(args, result, f"showed {args.mode} mode for {result['simulated_s']:.2f} s")


def cmd_heart(args) -> None:
    from diagrams.heart import load_scenario, run_heart

    scenario = load_scenario(args.scenario, args.scenario_text)
    if args.robot:
        scenario.robot = _params(args)
    points = [int(p) for p in args.points.split(",")] if args.points != "all" else [42, 82, 162, 322]
    json_file = args.json if isinstance(args.json, str) else None  # --json FILE; plain --json: stdout
    if json_file:
        args.json = False

    def run(hardware=None):
        return run_heart(
            scenario,
            points,
            args.runs,
            args.seed,
            args.out,
            json_file,
            record=args.meshcat,
            jobs=args.jobs,
            hardware=hardware,
        )

    if not args.hardware:
        payload, text = run()
    elif not args.port or not args.camera:
        raise CliError("--hardware needs --port PATH (or 'emulator') and --camera SOURCE")
    else:
        from diagrams.hardware_run import hardware_session

        # Ctrl-C must stop the robot even where the shell started us with SIGINT ignored (a background job).
        signal.signal(signal.SIGINT, signal.default_int_handler)
        with hardware_session(args.port, args.camera, args.out) as hardware:
            payload, text = run(hardware)  # run_heart runs one job and records nothing on hardware
    _emit(args, payload, text)


def cmd_emulate_teensy(args) -> None:
    import threading

    from hardware_interface.teensy_emulator import EmulatorConfig, PtyEmulator

    config = EmulatorConfig(
        drop_probability=args.drop, corrupt_probability=args.corrupt, reply_delay=args.delay
    )
    emulator = PtyEmulator(args.link, config)
    print(args.link, flush=True)  # the path to open, as the first line on stdout
    server = threading.Thread(
        target=emulator.serve, args=(args.duration,), kwargs={"unplug_at": args.unplug_at}
    )
    server.start()
    with contextlib.suppress(KeyboardInterrupt):
        while server.is_alive():
            server.join(0.5)
            if args.parent_pid and not _alive(args.parent_pid):
                break  # whoever spawned us is gone: a dry run must not leave an emulator behind
    emulator.stop()
    server.join(5)


def _alive(pid: int) -> bool:
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def cmd_demo(args) -> None:
    from pathlib import Path

    from diagrams.heart import load_scenario, run_heart
    from diagrams.velocity_report import run_report

    # Both controllers, one run per point count (the noise seeds move the RMSE by under 0.01 px), keep the
    # demo to a few minutes; `ckm heart --runs 5` runs the paper's protocol.
    payload, texts = {}, []
    for controller in ("planar_map", "laser_ray"):
        scenario = load_scenario(text=f"{{controller: {controller}}}")
        result, text = run_heart(
            scenario, [42, 82, 162, 322], 1, 0, Path(args.out) / controller, record=True, jobs=args.jobs
        )
        payload[controller] = result
        texts.append(f"== controller: {controller}\n{text}")
    velocity, velocity_text = run_report(_params(args), out_dir=args.out, dt=2e-3)
    payload["velocity_kinematics"] = velocity
    _emit(args, payload, "\n\n".join(texts + [velocity_text]))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ckm", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, func: Callable, help_text: str, json_file: bool = False) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=help_text)
        if json_file:
            p.add_argument(
                "--json",
                nargs="?",
                const=True,
                default=False,
                metavar="FILE",
                help="machine-readable output: on stdout, or written to FILE",
            )
        else:
            p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
        p.add_argument("--robot", help="robot parameters YAML (default: the paper's robot)")
        p.set_defaults(func=func)
        return p

    q_help = "PHI1,KAPPA1,L1,PHI2,KAPPA2,L2,PHI3,KAPPA3,L3 in rad, 1/m, m"
    add("fk", cmd_fk, "tip pose from the paper's arc parameters (eq. 13)").add_argument(
        "--q", required=True, help=q_help
    )
    p = add("ik", cmd_ik, "arc parameters that reach a tip position (fixed backbone lengths)")
    p.add_argument("--target", required=True, help="X,Y,Z tip position in m")
    p.add_argument("--axis", help="optional AX,AY,AZ direction of the tip's z axis")
    add("cables", cmd_cables, "cable lengths and slider displacements (eq. 6-10)").add_argument(
        "--q", required=True, help=q_help
    )
    p = add("velocity", cmd_velocity, "the paper's velocity-kinematics simulation (section 3.2, Table 3)")
    p.add_argument("--out", default="out", help="folder for the results (default: out)")
    p.add_argument("--dt", type=float, default=1e-3, help="integration step in s (default: 0.001)")
    p.add_argument("--duration", type=float, default=4.0, help="duration in s (default: 4)")
    p = add("show", cmd_show, "the robot in Meshcat (localhost) with sliders for bending or the sliders")
    p.add_argument("--mode", choices=["kinematic", "tendon"], default="kinematic")
    p.add_argument("--duration", type=float, help="end after this many simulated seconds")
    p.add_argument("--record", help="save a self-contained HTML recording here, e.g. out/show.html")
    p.add_argument("--port", type=int, help="Meshcat port (default: the first free one from 7000)")
    p = add(
        "heart", cmd_heart, "eye-to-hand heart tracking, simulated (section 3.3, Table 4)", json_file=True
    )
    p.add_argument(
        "--points", default="all", help="42, 82, 162, 322, a comma-separated list, or all (default)"
    )
    p.add_argument("--runs", type=int, default=5, help="runs per point count, each with its own noise seed")
    p.add_argument("--seed", type=int, default=0, help="seed of the first run (default 0)")
    p.add_argument("--meshcat", action="store_true", help="record the first run of each count (OUT/*.html)")
    p.add_argument("--out", default="out", help="folder for the results (default: out)")
    p.add_argument("--jobs", type=int, default=2, help="runs in parallel processes (default 2)")
    p.add_argument("--scenario", help="scenario YAML (default: diagrams/scenarios/heart.yaml's values)")
    p.add_argument("--scenario-text", dest="scenario_text", help="YAML overriding scenario fields")
    p.add_argument(
        "--hardware", action="store_true", help="run on the robot (the wall clock) instead of simulating"
    )
    p.add_argument("--port", help="with --hardware: the Teensy's serial port, or 'emulator' for a dry run")
    p.add_argument(
        "--camera", help="with --hardware: a device index, a video file, a stream URL or 'realsense'"
    )
    p = add("emulate-teensy", cmd_emulate_teensy, "a Teensy emulator on a pty; prints the path to open")
    p.add_argument(
        "--link", default="/tmp/ckm-teensy", help="symlink to the live pty (default /tmp/ckm-teensy)"
    )
    p.add_argument("--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    p.add_argument("--drop", type=float, default=0.0, help="probability of dropping an incoming frame")
    p.add_argument("--corrupt", type=float, default=0.0, help="probability of corrupting an outgoing frame")
    p.add_argument("--delay", type=float, default=0.0, help="extra delay of every reply [s]")
    p.add_argument(
        "--unplug-at", dest="unplug_at", type=float, help="unplug (close the pty) after this many s"
    )
    p.add_argument("--parent-pid", dest="parent_pid", type=int, help="exit when this process has exited")
    p = add("demo", cmd_demo, "the main simulated experiment, results beside the paper's")
    p.add_argument("--out", default="out", help="folder for the results (default: out)")
    p.add_argument("--jobs", type=int, default=2, help="heart runs in parallel processes (default 2)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except (CliError, UnreachableError, ValueError, RuntimeError) as e:
        print(f"ckm {args.command}: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
