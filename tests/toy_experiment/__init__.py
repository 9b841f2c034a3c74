"""A toy experiment, registered by ``tests/test_registry.py`` with one line: a random walk whose trial
succeeds when the walk ends within ``tolerance`` of where it started. It shows the whole seam: a scenario
type, its cases, a trial that writes a file, a judge, a summary and a table."""

import dataclasses
import json
from pathlib import Path

import numpy as np

from ckm_drake import declared
from ckm_drake.declared import param
from diagrams.experiments.base import Experiment, Trial


@dataclasses.dataclass
class WalkScenario:
    steps: int = param(100, unit="steps", range=(1, 10_000))
    """Steps of the walk."""
    step: float = param(0.01, unit="m", range=(0.0, 1.0))
    """Length of one step."""
    tolerance: float = param(0.15, unit="m", range=(0.0, 10.0))
    """A trial succeeds when its walk ends this close to its start."""


class Walk(Experiment):
    name = "toy"
    help = "a random walk (the registry's toy example)"
    json_name = "walk.json"
    payload_name = "random_walk"
    files = "walk_*.json"
    output_globs = ("walk_*.json",)
    success_means = "the walk ends within tolerance of its start"
    campaign_metrics = ("distance",)
    station = False

    def scenario_type(self) -> type:
        return WalkScenario

    def validate(self, scenario) -> None:
        declared.check(scenario)

    def add_options(self, parser, campaign: bool) -> None:
        parser.add_argument("--dims", choices=["1", "2", "both"], default="both")

    def cases(self, args) -> list[dict]:
        return [{"dims": int(d)} for d in (["1", "2"] if args.dims == "both" else [args.dims])]

    def tag(self, case: dict, k: int) -> str:
        return f"walk_{case['dims']}d_{k + 1}"

    def run_trial(self, trial: Trial, prepared, out_dir: Path, hardware=None, progress=None) -> dict:
        s = trial.scenario
        rng = np.random.default_rng(trial.seed)
        path = np.cumsum(rng.choice([-s.step, s.step], (s.steps, trial.case["dims"])), axis=0)
        metrics = {"seed": trial.seed, "distance": float(np.linalg.norm(path[-1])), "tolerance": s.tolerance}
        (out_dir / f"{trial.tag}.json").write_text(json.dumps(metrics))
        return metrics

    def judge(self, case: dict, metrics: dict) -> tuple[bool, str]:
        ok = metrics["distance"] <= metrics["tolerance"]
        return ok, "" if ok else "wandered off"

    def summarize(self, case: dict, results: list[dict], prepared) -> dict:
        return {"trials_run": results, "mean_distance": float(np.mean([r["distance"] for r in results]))}

    def format_table(self, results: dict) -> str:
        return "\n".join(f"{k}: mean distance {r['mean_distance']:.3f} m" for k, r in results.items())


EXPERIMENT = Walk()
