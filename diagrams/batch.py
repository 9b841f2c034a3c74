"""The one batch driver: an experiment's trials of each case (``jobs`` processes in simulation, one after the
other on the robot), the batch's JSON written whole at the end, also when a trial fails or a signal ends the
command, with every finished trial.

The output folder is held for the run (a second run on it is refused with the holder's pid), and an earlier
run's files there are moved aside into ``earlier-*/`` before the first trial writes (the run prints where).
A refused run (bad input) stops before that and writes nothing.
"""

import contextlib
import sys
from pathlib import Path

from diagrams import outputs, runner
from diagrams.experiments import registry
from diagrams.experiments.base import Experiment, Trial
from diagrams.stations.session import hardware_session


def plan(
    experiment: Experiment,
    scenario,
    cases: list[dict],
    trials: int,
    seed: int,
    record: bool,
    log: str | None = None,
):
    """Every trial of a batch: ``trials`` seeds (``seed``, ``seed + 1``, ...) of each case, the first of each
    case recorded where ``record`` says, each logged where ``log`` says (the colour's format)."""
    return [
        Trial(experiment.name, scenario, case, seed + k, experiment.tag(case, k), record and k == 0, log)
        for case in cases
        for k in range(trials)
    ]


def run_trial(item: tuple[Trial, object, str]) -> tuple[Trial, dict]:
    """One trial in whatever process runs it (a pool's worker finds its experiment in the registry)."""
    trial, prepared, out = item
    return trial, registry.get(trial.experiment).run_trial(trial, prepared, Path(out))


def session(scenario, out: Path):
    """The hardware session of a scenario on the robot (or its emulator); nothing in simulation."""
    station = getattr(scenario, "station", None)
    if station is None or not station.on_hardware:
        return contextlib.nullcontext()
    camera = scenario.camera
    mode = (camera.width, camera.height, int(round(camera.fps)))
    homing = "parked" if station.parked else "switches"
    return hardware_session(station.link_port, station.camera, out, station.emulator, mode, homing)


def run_batch(
    experiment: Experiment,
    scenario,
    cases: list[dict],
    trials: int,
    seed: int,
    out_dir,
    json_path=None,
    record: bool = False,
    jobs: int = 2,
    quiet: bool = False,
    log: str | None = None,
):
    """Runs the batch and writes its files; returns (payload, text)."""
    out = Path(out_dir)
    json_file = Path(json_path) if json_path else out / experiment.json_name
    work = plan(experiment, scenario, cases, trials, seed, record, log)
    with outputs.hold(out):
        aside = outputs.set_aside(out, [experiment.json_name, *experiment.output_globs])
        if aside is not None and not quiet:
            print(
                f"ckm {experiment.name}: moved the earlier run's files in {out} to {aside}", file=sys.stderr
            )
        payload = {"experiment": experiment.payload_name, "scenario": scenario_dict(scenario), "results": {}}
        return _run(experiment, scenario, work, out, json_file, payload, jobs, quiet)


def _run(
    experiment: Experiment, scenario, work, out: Path, json_file: Path, payload: dict, jobs: int, quiet: bool
):
    progress = None if quiet else runner.Progress()
    finished: dict[str, list] = {experiment.label(t.case): [] for t in work}
    cases = {experiment.label(t.case): t.case for t in work}
    status, prepared = "failed", None
    try:
        with session(scenario, out) as hardware:
            if hardware is not None and (intrinsics := hardware.adopt_intrinsics(scenario.camera)):
                payload["camera_intrinsics"] = intrinsics  # the camera's own, not the scenario's
            prepared = experiment.prepare(scenario, hardware, progress)
            payload.update(experiment.payload_extra(scenario, prepared))
            if hardware is not None:  # one robot: the trials take turns
                results = (
                    (t, experiment.run_trial(t, prepared, out, hardware=hardware, progress=progress))
                    for t in work
                )
            else:
                results = runner.run_parallel(run_trial, [(t, prepared, str(out)) for t in work], jobs)
            for done, (trial, metrics) in enumerate(results, 1):
                finished[experiment.label(trial.case)].append((trial.seed, metrics))
                if progress:
                    verdict = experiment.verdict(trial.case, metrics)
                    label = experiment.label(trial.case)
                    progress(f"{done}/{len(work)} {experiment.unit}s; {label} seed {trial.seed}: {verdict}")
        status = "complete"
    except KeyboardInterrupt as e:
        status = f"interrupted ({e})" if str(e) else "interrupted"
        raise
    finally:
        if progress:
            progress.done()
        for label, done in finished.items():
            if done:
                ordered = [m for _, m in sorted(done, key=lambda sm: sm[0])]
                payload["results"][label] = experiment.summarize(cases[label], ordered, prepared)
        payload["status"] = status
        payload[f"finished_{experiment.unit}s"] = sum(len(r) for r in finished.values())
        payload[f"planned_{experiment.unit}s"] = len(work)
        runner.write_json(json_file, payload)  # the earlier run's is aside: this one's, however it ended
        if payload[f"finished_{experiment.unit}s"]:
            experiment.after_batch(out, payload)
    table = experiment.format_table(payload["results"])
    return payload, f"{table}\n\nwrote {json_file} and {experiment.files} in {out}"


def scenario_dict(scenario) -> dict:
    """The fully resolved scenario as plain data (what the JSON records of the run)."""
    import yaml
    from pydrake.common.yaml import yaml_dump_typed

    return yaml.safe_load(yaml_dump_typed(scenario))
