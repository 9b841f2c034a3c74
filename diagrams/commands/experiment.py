"""``ckm heart``, ``ckm plug``, ``ckm velocity``, ...: one command per registered experiment, each a batch of
trials run by ``diagrams.batch``. Every input is checked before the first trial, spawn or write."""

from diagrams.checks import existing_file, writable_dir
from diagrams.commands.common import emit, json_file, robot_params
from diagrams.experiments import registry
from diagrams.experiments.base import Experiment
from diagrams.options import (
    SEED,
    add_jobs,
    add_json,
    add_log,
    add_out,
    add_robot,
    add_scenario,
    add_station,
    integer,
)
from diagrams.scenario_yaml import load_typed


def add_experiment_options(p, exp: Experiment, campaign: bool) -> None:
    """The options an experiment's batch (``campaign``: its campaign) reads, and no other."""
    add_json(p, True)
    add_robot(p)
    exp.add_options(p, campaign)
    if exp.randomized:
        option = "--trials" if campaign else f"--{exp.unit}s"
        what = "per sweep value and case" if campaign else "per case, each with its own seed"
        p.add_argument(
            option,
            dest="trials",
            type=integer(1, 100_000 if campaign else 1000),
            default=exp.default_trials,
            help=f"{exp.unit}s {what} (default {exp.default_trials})",
        )
        p.add_argument("--seed", type=SEED, default=0, help=f"seed of the first {exp.unit} (default 0)")
    if exp.station and not campaign:
        p.add_argument(
            "--meshcat", action="store_true", help=f"record the first {exp.unit} of each case (OUT/*.html)"
        )
        add_station(p)
        if exp.logs:
            add_log(p)
    add_out(p, "out/campaign" if campaign else "out")
    add_jobs(p, exp.unit)
    add_scenario(p, exp.defaults_text)


def load_scenario(exp: Experiment, args):
    """The scenario from --scenario and --scenario-text, with --robot, the experiment's own options and the
    station shorthands applied, checked."""
    if args.scenario is not None:
        existing_file("--scenario", args.scenario)
    scenario = load_typed(exp.scenario_type(), args.scenario, args.scenario_text)
    robot = robot_params(args)
    if robot is not None:
        scenario.robot = robot
    exp.apply_options(args, scenario)
    if hasattr(args, "hardware"):
        station_shorthands(args, scenario)
    exp.validate(scenario)
    return scenario


def station_shorthands(args, scenario) -> None:
    """``--hardware --port --camera``: the scenario's station backend, port and camera."""
    if args.hardware:
        if not args.port or not args.camera:
            raise ValueError("--hardware needs --port PATH (or 'emulator') and --camera SOURCE")
        scenario.station.backend = "emulator" if args.port == "emulator" else "robot"
        scenario.station.port = "" if args.port == "emulator" else args.port
        scenario.station.camera = args.camera
    elif args.port or args.camera:
        raise ValueError("--port and --camera go with --hardware")
    if getattr(args, "plant_robot", None) is not None:
        if args.hardware or not hasattr(scenario, "plant"):
            raise ValueError("--plant-robot: only in simulation (the simulated robot)")
        existing_file("--plant-robot", args.plant_robot)
        scenario.plant.robot_file = args.plant_robot


def log_format(args, scenario) -> str | None:
    """``--log [FORMAT]`` / ``--no-log``: on by default on the robot (and its emulator), off in simulation."""
    if getattr(args, "log", None) is None:
        station = getattr(scenario, "station", None)
        return "png" if station is not None and station.on_hardware and hasattr(args, "log") else None
    return args.log or None


def run(args) -> None:
    from diagrams.batch import run_batch

    exp = registry.get(args.experiment)
    scenario = load_scenario(exp, args)
    cases = exp.cases(args)
    exp.check_before_start(scenario)
    json_path = json_file(args)
    writable_dir("--out", args.out)
    payload, text = run_batch(
        exp,
        scenario,
        cases,
        getattr(args, "trials", 1),
        getattr(args, "seed", 0),
        args.out,
        json_path,
        record=getattr(args, "meshcat", False),
        jobs=args.jobs,
        log=log_format(args, scenario),
    )
    emit(args, payload, text)


def register(sub) -> None:
    for name in registry.names():
        exp = registry.get(name)
        p = sub.add_parser(name, help=exp.help, description=exp.help)
        add_experiment_options(p, exp, campaign=False)
        p.set_defaults(func=run, experiment=name)
