"""Eye-to-hand heart tracking (paper section 3.3, Table 4): the experiment's declaration for the registry."""

from pathlib import Path

from ckm_drake.heart import POINT_COUNTS
from diagrams.experiments.base import Experiment, Trial


def parse_points(text: str) -> list[int]:
    """``--points``: 42, 82, 162, 322, a comma-separated list of them, or all."""
    if text == "all":
        return sorted(POINT_COUNTS)
    allowed = ", ".join(map(str, sorted(POINT_COUNTS)))
    try:
        points = [int(p) for p in text.split(",")]
    except ValueError:
        raise ValueError(
            f"--points {text!r}; allowed: {allowed}, a comma-separated list of them, or all"
        ) from None
    for n in points:
        if n not in POINT_COUNTS:
            raise ValueError(f"--points {n}; allowed: {allowed} (Table 4), a list of them, or all")
    if len(set(points)) != len(points):
        raise ValueError(f"--points {text}: each point count once")
    return points


class Heart(Experiment):
    name = "heart"
    help = "eye-to-hand heart tracking, simulated (section 3.3, Table 4)"
    scenario = "diagrams.experiments.heart.scenario:HeartScenario"
    json_name = "heart.json"
    payload_name = "heart_tracking"
    unit = "run"
    files = "heart_*.csv/.png/.html/.mcap"
    output_globs = ("heart_*.csv", "heart_*.png", "heart_*.html", "heart_*.mcap", "teensy.log")
    logs = True
    success_means = "RMSE below the paper's for its point count"
    campaign_metrics = (
        "rmse",
        "true_rmse",
        "max_x",
        "max_y",
        "estimate_error.tip_rms_mm",
        "real_time_factor",
    )
    defaults_text = "diagrams/scenarios/heart.yaml's values"

    def add_options(self, parser, campaign: bool) -> None:
        default = "42" if campaign else "all"
        parser.add_argument(
            "--points",
            default=default,
            help=f"42, 82, 162, 322, a comma-separated list, or all (default {default})",
        )

    def cases(self, args) -> list[dict]:
        return [{"points": n} for n in parse_points(args.points)]

    def label(self, case: dict) -> str:
        return str(case["points"])

    def tag(self, case: dict, k: int) -> str:
        return f"heart_{case['points']}_run{k + 1}"

    def prepare(self, scenario, hardware=None, progress=None):
        from diagrams.experiments.heart.experiment import calibrate

        return calibrate(scenario, progress, hardware)

    def payload_extra(self, scenario, prepared) -> dict:
        if prepared is None:
            return {}
        return {
            "calibration": {
                "R": prepared.R.tolist(),
                "T": prepared.T.tolist(),
                "residual_rms_m": prepared.residual_rms,
            }
        }

    def run_trial(self, trial: Trial, prepared, out_dir: Path, hardware=None, progress=None) -> dict:
        from diagrams.experiments.heart.experiment import run_once
        from diagrams.experiments.heart.report import plot_run

        n = trial.case["points"]
        record = trial.record and hardware is None
        metrics, data = run_once(
            trial.scenario,
            n,
            prepared,
            seed=trial.seed,
            out_dir=out_dir,
            tag=trial.tag,
            record=record,
            progress=progress,
            hardware=hardware,
            log=trial.log,
        )
        if record:
            plot_run(out_dir / f"heart_{n}.png", data, n)
        return metrics

    def replay(self, log, scenario, out: Path) -> Path:
        from diagrams.experiments.heart.experiment import replay_run
        from diagrams.flight.replay import end_time, replay_inputs

        if "image_map" not in log.run:
            from ckm_drake.flight_log.reader import LogError

            raise LogError(f"{log.path}: its run record has no 'image_map' (the calibration)")
        return replay_run(scenario, log.run, replay_inputs(log), out, end_time(log))

    def judge(self, case: dict, metrics: dict) -> tuple[bool, str]:
        from ckm_drake.heart import PAPER_TABLE4

        success = metrics["rmse"] < PAPER_TABLE4[case["points"]]["rmse"]
        return success, "" if success else "RMSE at or above the paper's"

    def verdict(self, case: dict, metrics: dict) -> str:
        return f"RMSE {metrics['rmse']:.2f} px"

    def summarize(self, case: dict, results: list[dict], prepared) -> dict:
        from ckm_drake.heart import PAPER_TABLE4
        from diagrams.experiments.heart.report import average

        return {"runs": results, "average": average(results), "paper": PAPER_TABLE4[case["points"]]}

    def format_table(self, results: dict) -> str:
        from diagrams.experiments.heart.report import format_table

        return format_table(results)

    def demo(self, out: Path, jobs: int, robot) -> tuple[dict, str]:
        """Both controllers, one run per point count (the noise seeds move the RMSE by under 0.01 px);
        ``ckm heart --runs 5`` runs the paper's protocol."""
        from diagrams.batch import run_batch
        from diagrams.experiments.heart.scenario import load_scenario

        payload, texts = {}, []
        for controller in ("planar_map", "laser_ray"):
            scenario = load_scenario(text=f"{{controller: {controller}}}")
            if robot is not None:
                scenario.robot = robot
            cases = [{"points": n} for n in sorted(POINT_COUNTS)]
            payload[controller], text = run_batch(
                self, scenario, cases, 1, 0, out / controller, record=True, jobs=jobs
            )
            texts.append(f"== controller: {controller}\n{text}")
        return payload, "\n\n".join(texts)


EXPERIMENT = Heart()
