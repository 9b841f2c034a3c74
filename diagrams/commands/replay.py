"""``ckm replay LOG``: a flight log's perception and controller run again, open loop, on its frames and
slider statuses; the commands they compute beside the logged ones (``diagrams/flight/replay.py``)."""

from pathlib import Path

from diagrams.checks import writable_dir
from diagrams.commands.common import emit, json_file
from diagrams.options import add_json, add_out

HELP = "run a flight log's perception and controller again on its frames; compare the commands"
FILES = ("replay.json", "replay.mcap", "commands.csv")


def replaying() -> list[str]:
    from diagrams.experiments import registry
    from diagrams.experiments.base import Experiment

    return [n for n in registry.names() if type(registry.get(n)).replay is not Experiment.replay]


def logged_scenario(log, exp, scenario_text: str | None):
    """The scenario attached to the log, updated by ``--scenario-text``, checked."""
    import tempfile

    from diagrams.scenario_yaml import load_typed

    with tempfile.NamedTemporaryFile("wb", suffix=".yaml") as f:
        f.write(log.attachments["scenario.yaml"])
        f.flush()
        try:
            scenario = load_typed(exp.scenario_type(), f.name, scenario_text)
        except ValueError as e:
            raise ValueError(f"{log.path}: its scenario: {e}".replace("--scenario: ", "")) from None
    exp.validate(scenario)
    return scenario


def run(args) -> None:
    from ckm_drake.flight_log.reader import FlightLog
    from diagrams import outputs, runner
    from diagrams.experiments import registry
    from diagrams.flight.recording import file_sha256
    from diagrams.flight.replay import compare, open_log
    from diagrams.signals import stop_in

    log = open_log(args.log, replaying())
    exp = registry.get(log.run["experiment"])
    scenario = logged_scenario(log, exp, args.scenario_text)
    exp.check_before_start(scenario)
    json_path = json_file(args)
    out = writable_dir("--out", args.out)
    with outputs.hold(out):
        outputs.set_aside(out, list(FILES))
        stopped = None
        try:
            replayed = exp.replay(log, scenario, out)
        except Exception as e:  # noqa: BLE001 - a stop signal inside the run: what it replayed is written
            if (stopped := stop_in(e)) is None:
                raise
        except KeyboardInterrupt as e:
            stopped = stop_in(e) or e
        if stopped is not None:
            replayed = out / "replay.mcap"  # closed by the run's own clean-up, up to where it stopped
        comparison = compare(log, FlightLog(replayed))
        comparison.write_csv(out / "commands.csv")
        model = getattr(scenario, "model_path", None)
        payload = {
            "log": str(log.path),
            "experiment": exp.name,
            "case": log.run["case"],
            "seed": log.run["seed"],
            "truncated": log.truncated,
            "scenario_text": args.scenario_text,
            "frames": sum(1 for m in log.json("/camera0/frame") if not m.get("initial")),
            **comparison.summary(),
            "model_changed": model is not None and file_sha256(model) != log.run.get("model_sha256"),
            "replay_log": str(replayed),
            "commands_csv": str(out / "commands.csv"),
            "status": "complete" if stopped is None else "stopped",
        }
        runner.write_json(Path(json_path) if json_path else out / "replay.json", payload)
        if stopped is not None:
            raise stopped
    parted = payload["first_divergence_time_s"]
    text = (
        f"replayed {payload['frames']} frames of {log.path}: "
        f"{payload['commands_compared']} set-points compared, "
        f"max difference {payload['max_command_difference']:.3g} m, "
        + ("identical throughout" if parted is None else f"parting at t = {parted:.3f} s")
        + f"\nwrote {out / 'replay.json'}, {out / 'replay.mcap'} and {out / 'commands.csv'}"
    )
    emit(args, payload, text)


def register(sub) -> None:
    p = sub.add_parser("replay", help=HELP, description=HELP)
    p.add_argument("log", help="a flight log (OUT/*.mcap of a run with --log)")
    add_json(p, True)
    add_out(p, "out/replay")
    p.add_argument(
        "--scenario-text", dest="scenario_text", help="YAML overriding the logged scenario's fields"
    )
    p.set_defaults(func=run)
