"""What an experiment declares, so that one batch driver, ``ckm campaign`` and ``ckm demo`` can run it.

An experiment is a folder under ``diagrams/experiments/`` whose ``__init__.py`` defines ``EXPERIMENT``, an
instance of a subclass of :class:`Experiment`, and one line in ``registry.py``. It says:

- its scenario type (a dataclass, loaded from YAML and checked by ``validate``);
- its cases (what varies within a batch besides the seed: a point count, a task) from its own options;
- what the driver prepares once per scenario before any trial (a calibration, a solved start);
- how to run one trial (writing its own files under the output folder) and how to judge it;
- how to summarize a case's trials and print a batch's table.

The ``__init__.py`` imports nothing heavy at module level: the CLI builds every parser from it.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
from pathlib import Path


@dataclasses.dataclass
class Trial:
    """One trial as a worker runs it (picklable: it crosses to spawned processes and Ray workers)."""

    experiment: str
    scenario: object
    case: dict
    seed: int
    tag: str
    """The trial's file stem under the output folder."""
    record: bool = False
    """Write a Meshcat recording and a plot (the first trial of each case, on request)."""
    log: str | None = None
    """Write the trial's flight log, ``{tag}.mcap``, its colour in this format ('png' or 'jpeg')."""


class Experiment:
    """The hooks an experiment defines; the defaults fit an experiment with one case and no preparation."""

    name: str = ""
    help: str = ""
    """One line for ``ckm --help``."""
    json_name: str = ""
    """The batch's JSON file in the output folder."""
    payload_name: str = ""
    """``payload["experiment"]``."""
    unit: str = "trial"
    """What one trial is called in help and progress ('run' for the heart)."""
    files: str = ""
    """The trials' files, for the line that says what was written."""
    output_globs: tuple[str, ...] = ()
    """Every file a batch of this experiment writes in its folder (globs): a rerun moves an earlier run's
    aside before it writes."""
    success_means: str = ""
    """What a successful trial is, for a campaign's summary."""
    campaign_metrics: tuple[str, ...] = ()
    """The metrics a campaign summarizes per group (dotted for nested ones)."""
    default_trials: int = 5
    randomized: bool = True
    """Trials differ by their seed (``--seed``, ``--trials``); False: one deterministic trial per case."""
    station: bool = True
    """Runs a station: takes ``--hardware``, ``--port``, ``--camera`` and ``--meshcat``."""
    logs: bool = False
    """Writes flight logs (``--log``; ``Trial.log``) and replays them (``replay``)."""
    defaults_text: str = ""
    """Where the scenario's defaults come from, for ``--scenario``'s help."""

    scenario: str = ""
    """Where the scenario type is, 'module:Class'; the module's ``validate_scenario`` checks one (or
    override ``scenario_type`` and ``validate``)."""

    def scenario_type(self) -> type:
        module, name = self.scenario.split(":")
        return getattr(importlib.import_module(module), name)

    def validate(self, scenario) -> None:
        """Raises ValueError with one line naming the first bad field, its value and what is allowed."""
        importlib.import_module(self.scenario.split(":")[0]).validate_scenario(scenario)

    def add_options(self, parser: argparse.ArgumentParser, campaign: bool) -> None:
        """The experiment's own options (its cases), on ``ckm NAME`` and ``ckm campaign NAME``."""

    def cases(self, args: argparse.Namespace) -> list[dict]:
        return [{}]

    def apply_options(self, args: argparse.Namespace, scenario) -> None:
        """Options that set a scenario field (``--model``)."""

    def label(self, case: dict) -> str:
        """The key of a case's results in the payload."""
        return "_".join(str(v) for v in case.values()) or "all"

    def tag(self, case: dict, k: int) -> str:
        return f"{self.label(case)}_trial{k + 1}"

    def check_before_start(self, scenario) -> None:
        """Refusals that need more than the scenario's fields (a socket out of reach); before any trial."""

    def prepare(self, scenario, hardware=None, progress=None) -> object:
        """What every trial of ``scenario`` needs and the driver computes once (picklable)."""
        return None

    def run_trial(self, trial: Trial, prepared, out_dir: Path, hardware=None, progress=None) -> dict:
        """Runs one trial, writing its files under ``out_dir``; returns its metrics."""
        raise NotImplementedError

    def replay(self, log, scenario, out: Path) -> Path:
        """``ckm replay``: the trial of flight log ``log`` (a ``FlightLog``) run again on its frames and
        statuses with ``scenario``; writes its own log under ``out`` and returns its path."""
        raise ValueError(f"experiment {self.name!r} has no replay")

    def judge(self, case: dict, metrics: dict) -> tuple[bool, str]:
        """(success, the failure's reason) of a trial's metrics."""
        raise NotImplementedError

    def verdict(self, case: dict, metrics: dict) -> str:
        """A short line on one trial, for the progress line."""
        success, reason = self.judge(case, metrics)
        return "success" if success else reason

    def summarize(self, case: dict, results: list[dict], prepared) -> dict:
        """A case's entry in the payload's ``results``."""
        return {"trials_run": results}

    def payload_extra(self, scenario, prepared) -> dict:
        """Fields of the payload besides the results (a calibration, the model)."""
        return {}

    def format_table(self, results: dict) -> str:
        return ""

    def after_batch(self, out: Path, payload: dict) -> None:
        """Files made from the whole batch, after its JSON (a plot)."""

    def demo(self, out: Path, jobs: int, robot) -> tuple[dict, str]:
        """This experiment's part of ``ckm demo``: (payload, text)."""
        raise NotImplementedError
