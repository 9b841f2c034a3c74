"""The ``ckm`` command line: kinematics queries and the experiments, in SI units.

Every subcommand has ``--help`` and ``--json`` (machine-readable output on stdout). Every input is checked
before any work starts; a bad one gets exit status 2 and one line on stderr naming the option or field, the
bad value and the allowed range (with ``--json`` also a JSON error object on stdout). SIGINT, SIGTERM and
SIGHUP end a run the same way: results written, workers stopped, the robot disabled; exit 128 + signal.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from diagrams.checks import existing_file, one_line, writable_dir, writable_file
from diagrams.signals import Stopped, install_stop_handlers, stop_in

NUMBER_LIST_OPTIONS = ("--q", "--target", "--axis")
DEFAULT_MODEL = Path(__file__).parent.parent / "ckm_drake" / "models" / "socket_plug" / "model.onnx"
"""The shipped socket/plug detector."""
"""Options that take a comma-separated list of numbers, which may start with a minus sign."""


class CliError(Exception):
    """A user error: printed to stderr without a traceback."""


class _Parser(argparse.ArgumentParser):
    """argparse's errors as a CliError: one line, exit 2, JSON too where asked for."""

    def error(self, message: str):
        raise CliError(message)


def _floats(text: str, count: int, name: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError as e:
        raise CliError(f"{name} {text!r}: expected {count} comma-separated numbers") from e
    if len(values) != count:
        raise CliError(f"{name}: expected {count} comma-separated numbers; got {len(values)}")
    if not np.all(np.isfinite(values)):
        raise CliError(f"{name} {text}: allowed: finite numbers (no nan or inf)")
    return values


def _finite(text: str) -> float:
    """argparse type: a finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text}; allowed: a finite number")
    return value


def _positive(text: str) -> float:
    value = _finite(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text}; allowed: > 0")
    return value


def _non_negative(text: str) -> float:
    value = _finite(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"{text}; allowed: >= 0")
    return value


def _probability(text: str) -> float:
    value = _finite(text)
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"{text}; allowed: a probability in [0, 1]")
    return value


def _integer(lo: int, hi: int) -> Callable[[str], int]:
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


def _input_size(text: str) -> int:
    value = _integer(64, 1280)(text)
    if value % 32:
        raise argparse.ArgumentTypeError(f"{text}; allowed: a multiple of 32 in 64-1280")
    return value


def _params(args):
    from ckm_drake.params import RobotParams, load_robot_params

    if args.robot is None:
        return RobotParams()
    existing_file("--robot", args.robot)
    try:
        return load_robot_params(args.robot)
    except Exception as e:  # noqa: BLE001 - YAML syntax, unknown fields, wrong types and bad values alike
        raise CliError(f"--robot {args.robot}: {one_line(e)}") from e


def _emit(args, payload: dict, text: str) -> None:
    print(json.dumps(payload) if args.json is True else text)


def _json_file(args) -> str | None:
    """``--json FILE`` (checked for writing, not yet written), or None for a plain ``--json``/none."""
    if isinstance(args.json, str):
        writable_file("--json", args.json)
        return args.json
    return None


def cmd_fk(args) -> None:
    from ckm_drake.kinematics import Coordinates, forward_kinematics
    from ckm_drake.limits import validate_config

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
    from ckm_drake.kinematics import Coordinates, bending_to_arc_config, forward_kinematics
    from ckm_drake.resolved_rates import inverse_kinematics

    params = _params(args)
    target = _floats(args.target, 3, "--target")
    axis = _floats(args.axis, 3, "--axis") if args.axis else None
    if axis is not None and np.linalg.norm(axis) < 1e-9:
        raise CliError(f"--axis {args.axis}: allowed: a non-zero direction")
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
    from ckm_drake.cables import robot_cable_lengths, slider_displacements
    from ckm_drake.kinematics import Coordinates, to_local
    from ckm_drake.limits import validate_config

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

    params = _params(args)
    if args.record is not None:
        writable_file("--record", args.record)
    if args.duration is not None and args.duration > 86400:
        raise CliError(
            f"--duration {args.duration}; allowed: up to 86400 s (leave it out to run until Ctrl-C)"
        )
    result = run_show(params, args.mode, args.duration, args.record, args.port)
    _emit(args, result, f"showed {args.mode} mode for {result['simulated_s']:.2f} s")


def _points(text: str) -> list[int]:
    from ckm_drake.heart import POINT_COUNTS

    if text == "all":
        return sorted(POINT_COUNTS)
    allowed = ", ".join(map(str, sorted(POINT_COUNTS)))
    try:
        points = [int(p) for p in text.split(",")]
    except ValueError:
        raise CliError(
            f"--points {text!r}; allowed: {allowed}, a comma-separated list of them, or all"
        ) from None
    for n in points:
        if n not in POINT_COUNTS:
            raise CliError(f"--points {n}; allowed: {allowed} (Table 4), a list of them, or all")
    if len(set(points)) != len(points):
        raise CliError(f"--points {text}: each point count once")
    return points


def _experiment_scenario(args, load_scenario, validate_scenario):
    """An experiment's scenario from --scenario and --scenario-text, with --robot and the command line's
    station shorthands applied, checked."""
    if args.scenario is not None:
        existing_file("--scenario", args.scenario)
    scenario = load_scenario(args.scenario, args.scenario_text)
    if args.robot is not None:
        scenario.robot = _params(args)
    _station_shorthands(args, scenario)
    validate_scenario(scenario)
    return scenario


def _station_shorthands(args, scenario) -> None:
    """``--hardware --port --camera``: the scenario's station backend, port and camera."""
    if args.hardware:
        if not args.port or not args.camera:
            raise CliError("--hardware needs --port PATH (or 'emulator') and --camera SOURCE")
        scenario.station.backend = "emulator" if args.port == "emulator" else "robot"
        scenario.station.port = "" if args.port == "emulator" else args.port
        scenario.station.camera = args.camera
    elif args.port or args.camera:
        raise CliError("--port and --camera go with --hardware")


def cmd_heart(args) -> None:
    from diagrams.experiments.heart.experiment import run_heart
    from diagrams.experiments.heart.scenario import load_scenario, validate_scenario

    scenario = _experiment_scenario(args, load_scenario, validate_scenario)
    points = _points(args.points)
    json_file = _json_file(args)
    writable_dir("--out", args.out)
    payload, text = run_heart(
        scenario, points, args.runs, args.seed, args.out, json_file, record=args.meshcat, jobs=args.jobs
    )
    _emit(args, payload, text)


def cmd_plug(args) -> None:
    from diagrams.experiments.plug.experiment import nominal_start, run_plug
    from diagrams.experiments.plug.scenario import load_scenario, validate_scenario

    scenario = _experiment_scenario(args, load_scenario, validate_scenario)
    model = existing_file("--model", args.model)
    json_file = _json_file(args)
    writable_dir("--out", args.out)
    nominal_start(scenario)  # the socket must be reachable: refused here, before any trial starts
    tasks = ["unplug", "plugin"] if args.task == "both" else [args.task]
    payload, text = run_plug(
        scenario,
        tasks,
        args.trials,
        args.seed,
        args.out,
        model,
        json_file,
        record=args.meshcat,
        jobs=args.jobs,
    )
    _emit(args, payload, text)


def cmd_campaign(args) -> None:
    from diagrams.campaign.plan import make_plan, parse_sweep
    from diagrams.campaign.run import run_campaign

    if args.experiment == "heart":
        from diagrams.experiments.heart.scenario import load_scenario, validate_scenario

        if args.task is not None:
            raise CliError("--task goes with plug; heart takes --points")
        cases = [{"points": n} for n in _points(args.points or "42")]
    else:
        from diagrams.experiments.plug.scenario import load_scenario, validate_scenario

        if args.points is not None:
            raise CliError("--points goes with heart; plug takes --task")
        task = args.task or "both"
        cases = [{"task": t} for t in (["unplug", "plugin"] if task == "both" else [task])]
    if args.hardware or args.meshcat:
        option = "--hardware" if args.hardware else "--meshcat"
        raise CliError(f"{option}: not in a campaign (simulated, unrecorded); allowed: ckm heart|plug")
    scenario = _experiment_scenario(args, load_scenario, validate_scenario)
    if scenario.station.on_hardware:
        raise CliError(f"station.backend = {scenario.station.backend!r}; allowed: 'simulated' in a campaign")
    if args.address and args.engine != "ray":
        raise CliError(f"--address {args.address}: goes with --engine ray")
    if args.engine == "ray":
        from diagrams.campaign.engines import import_ray

        import_ray()  # a missing extra is refused here, before any trial
    sweeps = [parse_sweep(text) for text in args.sweep]
    specs = make_plan(args.experiment, scenario, validate_scenario, sweeps, cases, args.trials, args.seed)
    prepared = {}
    if args.experiment == "plug":
        from diagrams.experiments.plug.experiment import nominal_start, solved_starts

        for spec in {id(s.scenario): s for s in specs}.values():  # every variant's socket reachable
            nominal_start(spec.scenario)
        prepared = solved_starts()  # the workers use these, not a search of their own
    json_file = _json_file(args)
    writable_dir("--out", args.out)
    plan = {
        "sweeps": {s.field: list(s.values) for s in sweeps},
        "cases": cases,
        "trials_per_case": args.trials,
        "seed": args.seed,
        "scenario": args.scenario,
        "scenario_text": args.scenario_text,
    }
    payload, text = run_campaign(
        specs, args.out, engine=args.engine, jobs=args.jobs, address=args.address, json_path=json_file,
        plan=plan, prepared=prepared,
    )  # fmt: skip
    _emit(args, payload, text)


def cmd_emulate_teensy(args) -> None:
    import threading

    from hardware_interface.teensy_emulator import EmulatorConfig, PtyEmulator

    link = Path(args.link)
    if link.exists() or link.is_symlink():
        target = os.readlink(link) if link.is_symlink() else None
        if target is None or not target.startswith("/dev/pts/"):
            raise CliError(
                f"--link {args.link}: exists and is not an emulator's link to a pty; allowed: a free path"
            )
    writable_dir("--link's folder", link.parent if str(link.parent) else ".")
    if args.device == "firmware":
        _exec_firmware(args)
    config = EmulatorConfig(
        drop_probability=args.drop, corrupt_probability=args.corrupt, reply_delay=args.delay
    )
    emulator = PtyEmulator(args.link, config)
    print(args.link, flush=True)  # the path to open, as the first line on stdout
    server = threading.Thread(
        target=emulator.serve, args=(args.duration,), kwargs={"unplug_at": args.unplug_at}
    )
    server.start()
    try:
        while server.is_alive():
            server.join(0.5)
            if args.parent_pid and not _alive(args.parent_pid):
                break  # whoever spawned us is gone: a dry run must not leave an emulator behind
    except KeyboardInterrupt:
        pass
    finally:
        emulator.stop()
        server.join(5)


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
    ):
        if value is not None:
            argv += [option, str(value)]
    sys.stdout.flush()
    os.execv(binary, argv)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def cmd_demo(args) -> None:
    from diagrams.experiments.heart.experiment import run_heart
    from diagrams.experiments.heart.scenario import load_scenario
    from diagrams.experiments.plug.experiment import run_plug
    from diagrams.experiments.plug.scenario import load_scenario as load_plug_scenario
    from diagrams.velocity_report import run_report

    params = _params(args)
    out = writable_dir("--out", args.out)
    # Both controllers, one run per point count (the noise seeds move the RMSE by under 0.01 px), keep the
    # demo to a few minutes; `ckm heart --runs 5` runs the paper's protocol.
    payload, texts = {}, []
    for controller in ("planar_map", "laser_ray"):
        scenario = load_scenario(text=f"{{controller: {controller}}}")
        scenario.robot = params
        result, text = run_heart(
            scenario, [42, 82, 162, 322], 1, 0, out / controller, record=True, jobs=args.jobs
        )
        payload[controller] = result
        texts.append(f"== controller: {controller}\n{text}")
    velocity, velocity_text = run_report(params, out_dir=out, dt=2e-3)
    payload["velocity_kinematics"] = velocity
    # Eye-in-hand: one trial of each task with the default scene (`ckm plug --trials 5` for Table 5's n).
    plug_scenario = load_plug_scenario()  # its own tool mounts (the camera toed in), unless --robot says
    if args.robot is not None:
        plug_scenario.robot = params
    plug, plug_text = run_plug(plug_scenario, ["unplug", "plugin"], 1, 1, out / "plug", DEFAULT_MODEL,
                               record=True, jobs=args.jobs)  # fmt: skip
    payload["plug"] = plug
    _emit(args, payload, "\n\n".join(texts + [velocity_text, f"== eye-in-hand (Table 5)\n{plug_text}"]))


def cmd_dataset(args) -> None:
    from diagrams.dataset import DatasetConfig, frames_for_labelling, main_progress, write_dataset

    if args.from_video is not None:
        source = Path(args.from_video)
        if not source.exists():
            raise CliError(f"--from-video {args.from_video}: no such file or folder")
        out = writable_dir("--out", args.out)
        n = frames_for_labelling(source, out, every=args.every, progress=None if args.json else main_progress)
        if not args.json:
            print(file=sys.stderr)
        text = f"wrote {n} frames to {out}/images/unlabelled for labelling (YOLO txt in labels/unlabelled)"
        _emit(args, {"frames": n, "out": str(out)}, text)
        return
    out = writable_dir("--out", args.out)
    config = DatasetConfig(images=args.images, seed=args.seed, split=args.split)
    counts = write_dataset(config, out, None if args.json else main_progress)
    if not args.json:
        print(file=sys.stderr)
    text = (
        f"wrote {counts['images']} {args.split} images to {out}/images/{args.split} "
        f"({counts['socket']} socket and {counts['plug']} plug boxes; plug in {counts['plugged']}, loose in "
        f"{counts['loose']}, absent from {counts['absent']}) and {out}/data.yaml"
    )
    _emit(args, {"split": args.split, "out": str(out), **counts}, text)


def cmd_detector_eval(args) -> None:
    from diagrams.detector_eval import evaluate, format_figures
    from diagrams.runner import write_json

    model = existing_file("--model", args.model)
    data = Path(args.data)
    if not (data / "images" / args.split).is_dir():
        raise CliError(f"--data {args.data}: no images/{args.split} folder (make one with `ckm dataset`)")
    json_file = _json_file(args)
    figures = evaluate(model, data, args.split, input_size=args.input_size, score_threshold=args.threshold)
    figures["model"] = str(model)
    if json_file:
        write_json(Path(json_file), figures)
    _emit(args, figures, format_figures(figures))


def cmd_train_detector(args) -> None:
    from diagrams import detector_training

    if not (Path(args.data) / "data.yaml").is_file():
        raise CliError(f"--data {args.data}: no data.yaml (make one with `ckm dataset`)")
    writable_dir("--out", args.out)
    if args.init is not None:
        existing_file("--init", args.init)
        if not args.init.endswith(".pt"):
            raise CliError(
                f"--init {args.init}: not a .pt weights file (an earlier run's run/weights/best.pt)"
            )
    try:
        import torch  # noqa: F401
        import ultralytics  # noqa: F401
    except ImportError as e:
        raise CliError(
            f"training needs the optional extra: pip install -e '.[train]' ({e.name} is missing)"
        ) from e
    command = [
        "--data",
        args.data,
        "--out",
        args.out,
        "--epochs",
        str(args.epochs),
        "--imgsz",
        str(args.imgsz),
    ]
    status = detector_training.main(command + (["--init", args.init] if args.init else []))
    if status:
        raise CliError(f"training stopped with status {status}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="ckm", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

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

    jobs = _integer(1, 64)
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
    p.add_argument("--dt", type=_positive, default=1e-3, help="integration step in s (default: 0.001)")
    p.add_argument("--duration", type=_positive, default=4.0, help="duration in s (default: 4)")
    p = add("show", cmd_show, "the robot in Meshcat (localhost) with sliders for bending or the sliders")
    p.add_argument("--mode", choices=["kinematic", "tendon"], default="kinematic")
    p.add_argument("--duration", type=_positive, help="end after this many simulated seconds (> 0)")
    p.add_argument("--record", help="save a self-contained HTML recording here, e.g. out/show.html")
    p.add_argument("--port", type=_integer(1024, 65535), help="Meshcat port, 1024-65535 (default: from 7000)")
    p = add(
        "heart", cmd_heart, "eye-to-hand heart tracking, simulated (section 3.3, Table 4)", json_file=True
    )
    p.add_argument(
        "--points", default="all", help="42, 82, 162, 322, a comma-separated list, or all (default)"
    )
    p.add_argument(
        "--runs", type=_integer(1, 1000), default=5, help="runs per point count, each with its own noise seed"
    )
    _experiment_options(p, "run", "of each count", "diagrams/scenarios/heart.yaml's values")
    p = add(
        "plug", cmd_plug, "eye-in-hand unplug and plug-in, simulated (section 3.4, Table 5)", json_file=True
    )
    p.add_argument("--task", choices=["unplug", "plugin", "both"], default="both")
    p.add_argument(
        "--trials", type=_integer(1, 1000), default=5, help="randomized trials per task (default 5)"
    )
    _experiment_options(p, "trial", "of each task", "the PlugScenario's values")
    p.add_argument("--model", default=str(DEFAULT_MODEL), help="the ONNX detector (default: the shipped one)")
    p = add(
        "campaign",
        cmd_campaign,
        "many randomized trials of an experiment with parameter sweeps; resumable; local processes or Ray",
        json_file=True,
    )
    p.add_argument("experiment", choices=["heart", "plug"])
    p.add_argument("--trials", type=_integer(1, 100_000), default=5, help="trials per sweep value and case")
    p.add_argument(
        "--sweep", action="append", default=[], metavar="FIELD=V1,V2,...",
        help="a scenario field and its values (repeat for a grid), e.g. plant.spring_rate=2000,8000",
    )  # fmt: skip
    p.add_argument("--points", help="heart: 42, 82, 162, 322, a list or all (default 42)")
    p.add_argument("--task", choices=["unplug", "plugin", "both"], help="plug: the task (default both)")
    p.add_argument("--engine", choices=["local", "ray"], default="local", help="local processes, or Ray")
    p.add_argument("--address", help="with --engine ray: the cluster to join (default: start one here)")
    _experiment_options(p, "trial", "(not in campaigns)", "the experiment's defaults")
    p.set_defaults(out="out/campaign")
    p = add("emulate-teensy", cmd_emulate_teensy, "a Teensy emulator on a pty; prints the path to open")
    p.add_argument(
        "--link", default="/tmp/ckm-teensy", help="symlink to the live pty (default /tmp/ckm-teensy)"
    )
    p.add_argument("--duration", type=_positive, help="stop after this many seconds (default: until Ctrl-C)")
    p.add_argument("--drop", type=_probability, default=0.0, help="probability of dropping an incoming frame")
    p.add_argument(
        "--corrupt", type=_probability, default=0.0, help="probability of corrupting an outgoing frame"
    )
    p.add_argument("--delay", type=_non_negative, default=0.0, help="extra delay of every reply [s]")
    p.add_argument(
        "--unplug-at", dest="unplug_at", type=_positive, help="unplug (close the pty) after this many s"
    )
    p.add_argument(
        "--parent-pid", dest="parent_pid", type=_integer(1, 2**22), help="exit when this process has exited"
    )
    p.add_argument(
        "--device",
        choices=["python", "firmware"],
        default="python",
        help="the Python emulator, or the firmware's C++ core built for the PC (make -C firmware host)",
    )
    p = add("dataset", cmd_dataset, "labelled socket/plug images from the simulated D435i (YOLO txt)")
    p.add_argument("--images", type=_integer(1, 100_000), default=100, help="how many images (default 100)")
    p.add_argument("--seed", type=_integer(0, 2**31 - 1), default=0, help="the set's seed (default 0)")
    p.add_argument("--out", required=True, help="the data set's folder (images/, labels/, data.yaml)")
    p.add_argument("--split", choices=["train", "val", "test"], default="train")
    p.add_argument(
        "--from-video",
        dest="from_video",
        help="instead of rendering: a video file's frames (or a folder's images) to label, e.g. a D435i's",
    )
    p.add_argument(
        "--every", type=_integer(1, 10_000), default=10, help="with --from-video: every N-th frame"
    )
    p = add("detector", cmd_detector_eval, "detector figures on a labelled split (`ckm detector eval`)", True)
    p.add_argument("action", choices=["eval"])
    p.add_argument("--data", required=True, help="a data set folder from `ckm dataset`")
    p.add_argument("--split", choices=["train", "val", "test"], default="test")
    p.add_argument(
        "--model", default=str(DEFAULT_MODEL), help="an ONNX YOLO model (default: the shipped one)"
    )
    p.add_argument("--input-size", dest="input_size", type=_integer(64, 1280), default=320)
    p.add_argument("--threshold", type=_probability, default=0.25, help="operating score threshold")
    p = add("train-detector", cmd_train_detector, "train the socket/plug detector (needs the 'train' extra)")
    p.add_argument(
        "--data", required=True, help="a data set folder from `ckm dataset` (train and val splits)"
    )
    p.add_argument("--out", required=True, help="the model folder; a rerun resumes from its last epoch")
    p.add_argument("--epochs", type=_integer(1, 2000), default=60)
    p.add_argument("--imgsz", type=_input_size, default=320, help="network input size, a multiple of 32")
    p.add_argument("--init", help="fine-tune from an earlier run's MODEL_DIR/run/weights/best.pt")
    p = add("demo", cmd_demo, "the main simulated experiment, results beside the paper's")
    p.add_argument("--out", default="out", help="folder for the results (default: out)")
    p.add_argument("--jobs", type=jobs, default=2, help="heart runs in parallel processes, 1-64 (default 2)")
    return parser


def _experiment_options(p, unit: str, recorded: str, scenario_default: str) -> None:
    """The options every experiment has: seed, recording, output, processes, scenario and the station
    shorthands (``unit``: 'run' or 'trial')."""
    p.add_argument(
        "--seed", type=_integer(0, 2**31 - 1000), default=0, help=f"seed of the first {unit} (default 0)"
    )
    p.add_argument("--meshcat", action="store_true", help=f"record the first {unit} {recorded} (OUT/*.html)")
    p.add_argument("--out", default="out", help="folder for the results (default: out)")
    p.add_argument(
        "--jobs", type=_integer(1, 64), default=2, help=f"{unit}s in parallel processes, 1-64 (default 2)"
    )
    p.add_argument("--scenario", help=f"scenario YAML (default: {scenario_default})")
    p.add_argument("--scenario-text", dest="scenario_text", help="YAML overriding scenario fields")
    p.add_argument(
        "--hardware",
        action="store_true",
        help="run on the robot (the wall clock): station.backend 'robot', or 'emulator' with --port emulator",
    )
    p.add_argument("--port", help="with --hardware: the Teensy's serial port, or 'emulator' for a dry run")
    p.add_argument(
        "--camera", help="with --hardware: a device index, a video file, a stream URL or 'realsense'"
    )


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

        known = isinstance(e, CliError | ValueError | UnreachableError)
        if known:
            return _fail(argv, command, str(e))
        if isinstance(e, OSError):
            return _fail(argv, command, f"{e.strerror or e}{': ' + str(e.filename) if e.filename else ''}", 1)
        return _fail(argv, command, f"{type(e).__name__}: {e} (CKM_TRACEBACK=1 shows where)", 1, "failed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
