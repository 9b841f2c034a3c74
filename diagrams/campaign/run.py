"""The campaign driver: skips the trials ``DIR`` already holds, runs the rest on an engine, stores each
result as it arrives, shows progress, and writes the summary (JSON, CSV, table, plot) at the end, also when a
trial errs or a signal ends the campaign."""

import sys
import time
from pathlib import Path

from diagrams import outputs, runner
from diagrams.campaign import engines, summary
from diagrams.campaign.plan import TrialSpec
from diagrams.campaign.store import TrialStore
from diagrams.campaign.trials import error_record, run_spec
from diagrams.checks import one_line
from diagrams.experiments import registry
from diagrams.signals import stop_in


class CampaignProgress:
    """``done / total, failures, errors, time left`` on one stderr line."""

    def __init__(self, total: int, skipped: int, quiet: bool):
        self.total, self.skipped = total, skipped
        self.done = self.failures = self.errors = 0
        self.start = time.monotonic()
        self._line = None if quiet else runner.Progress()

    def add(self, record: dict) -> None:
        self.done += 1
        self.errors += record["status"] == "error"
        self.failures += record["status"] == "done" and not record["success"]
        if self._line:
            ran = self.done
            left = self.total - self.skipped - ran
            eta = (time.monotonic() - self.start) / ran * left
            self._line(
                f"{self.skipped + ran}/{self.total} trials, {self.failures} failed, {self.errors} errors, "
                f"about {eta / 60:.1f} min left"
            )

    def close(self) -> None:
        if self._line:
            self._line.done()


def run_campaign(specs: list[TrialSpec], out_dir: str | Path, *, engine: str = "local", jobs: int = 2,
                 address: str | None = None, json_path=None, plan: dict | None = None,
                 quiet: bool = False) -> tuple[dict, str]:  # fmt: skip
    """Runs every trial of ``specs`` that ``out_dir`` does not hold finished, each handed what the driver
    prepared once for its scenario (the experiment's ``prepare``); returns (payload, text). The folder is
    held for the campaign: a second campaign on it is refused."""
    out = Path(out_dir).resolve()
    with outputs.hold(out):
        return _run(specs, out, engine, jobs, address, json_path, plan, quiet)


def _run(specs, out: Path, engine, jobs, address, json_path, plan, quiet):
    experiment = specs[0].experiment
    store = TrialStore(out)
    finished = store.finished(s.key for s in specs)
    todo = [s for s in specs if s.key not in finished]
    notes = []
    if finished:
        notes.append(f"resuming: {len(finished)} of {len(specs)} trials already finished in {out}, skipped")
    retried = sum(1 for s in todo if store.get(s.key) is not None)
    if retried:
        notes.append(f"{retried} trials that ended in an error last time run again")
    if notes and not quiet:
        print("ckm campaign: " + "; ".join(notes), file=sys.stderr)
    records = dict(finished)
    progress = CampaignProgress(len(specs), len(finished), quiet)
    status = "failed"
    start = time.monotonic()
    try:
        prepared, failed = _prepare(experiment, todo)
        for spec in todo:  # a variant whose preparation failed: each of its trials ends in that error
            if (message := failed.get(id(spec.scenario))) is not None:
                record = error_record(spec, message)
                store.put(record)
                records[record["key"]] = record
                progress.add(record)
        todo = [s for s in todo if id(s.scenario) not in failed]
        items = [(s, str(out), prepared[id(s.scenario)]) for s in todo]
        if not todo:
            results = []  # nothing to run: no engine started
        elif engine == "ray":
            results = engines.ray(
                run_spec, items, jobs, address, lambda item, message: error_record(item[0], message)
            )
        else:
            results = engines.local(run_spec, items, jobs)
        for record in results:
            store.put(record)
            records[record["key"]] = record
            progress.add(record)
        status = "complete"
    except KeyboardInterrupt as e:
        status = f"interrupted ({e})" if str(e) else "interrupted"
        raise
    finally:
        progress.close()
        payload = _write_summary(specs, records, out, json_path, plan, status, engine,
                                 skipped=len(finished), wall=time.monotonic() - start)  # fmt: skip
    groups = payload["groups"]
    text = summary.format_table(experiment, groups, registry.get(experiment).success_means)
    files = f"wrote {payload['json']}, summary.csv, trials.csv"
    files += ", campaign.png" if payload["plot"] else ""
    return payload, f"{text}\n{files} and trials/ in {out}"


def _prepare(experiment: str, specs) -> tuple[dict, dict]:
    """The experiment's preparation once per scenario variant (the plan's specs of a variant share its
    scenario object), in the driver: ({id: prepared}, {id: the error of one that failed})."""
    prepared, failed = {}, {}
    for spec in specs:
        key = id(spec.scenario)
        if key in prepared or key in failed:
            continue
        try:
            prepared[key] = registry.get(experiment).prepare(spec.scenario)
        except Exception as e:  # noqa: BLE001 - the variant's trials carry the error, the others run
            if (stopped := stop_in(e)) is not None:
                raise stopped from None
            failed[key] = f"preparation: {type(e).__name__}: {one_line(e)}"
    return prepared, failed


def _write_summary(specs, records, out: Path, json_path, plan, status, engine, *, skipped, wall) -> dict:
    experiment = specs[0].experiment
    ordered = [records[s.key] for s in specs if s.key in records]
    groups = summary.summarize(experiment, ordered)
    json_file = Path(json_path) if json_path else out / "campaign.json"
    payload = {
        "experiment": experiment,
        "plan": plan or {},
        "engine": engine,
        "status": status,
        "planned_trials": len(specs),
        "finished_trials": sum(1 for r in ordered if r["status"] == "done"),
        "error_trials": sum(1 for r in ordered if r["status"] == "error"),
        "skipped_trials": skipped,
        "wall_s": wall,
        "success_means": registry.get(experiment).success_means,
        "groups": groups,
        "trials": ordered,
        "json": str(json_file),
        "plot": None,
    }
    if not ordered:  # nothing ran: an earlier summary stays as it was
        return payload
    summary.write_csv(out / "summary.csv", groups)
    summary.write_trials_csv(out / "trials.csv", ordered)
    try:
        summary.plot(out / "campaign.png", experiment, groups, list((plan or {}).get("sweeps", {})))
        payload["plot"] = str(out / "campaign.png")
    except ImportError:  # matplotlib is the 'notebooks' extra
        pass
    runner.write_json(json_file, payload)
    return payload
