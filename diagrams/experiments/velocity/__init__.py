"""The velocity-kinematics simulation (paper section 3.2, Table 3): the experiment's declaration for the
registry. A trial is one direction's three controllers; it has no randomness, so one trial per case."""

from pathlib import Path

from diagrams.experiments.base import Experiment, Trial

DIRECTIONS = ("+y", "+x")


class Velocity(Experiment):
    name = "velocity"
    help = "the paper's velocity-kinematics simulation (section 3.2, Table 3)"
    scenario = "diagrams.experiments.velocity.scenario:VelocityScenario"
    json_name = "velocity_kinematics.json"
    payload_name = "velocity_kinematics"
    files = "velocity_kinematics.csv/.png"
    output_globs = ("velocity_kinematics.*",)
    success_means = "every closed-loop run's largest error below the paper's largest in its direction"
    campaign_metrics = ("closed_loop_max_error_mm", "open_loop_max_error_mm")
    default_trials = 1
    randomized = False
    station = False
    defaults_text = "the VelocityScenario's values"

    def add_options(self, parser, campaign: bool) -> None:
        parser.add_argument(
            "--direction",
            choices=[*DIRECTIONS, "both"],
            default="both",
            help="the tip's direction (default both)",
        )
        if not campaign:
            from diagrams.options import finite_number

            parser.add_argument("--dt", type=finite_number(1e-5, 0.1, "s"), help="the scenario's dt [s]")
            parser.add_argument(
                "--duration", type=finite_number(1e-3, 60.0, "s"), help="the scenario's duration [s]"
            )

    def cases(self, args) -> list[dict]:
        return [{"direction": d} for d in (DIRECTIONS if args.direction == "both" else [args.direction])]

    def apply_options(self, args, scenario) -> None:
        for name in ("dt", "duration"):
            if getattr(args, name, None) is not None:
                setattr(scenario, name, getattr(args, name))

    def label(self, case: dict) -> str:
        return case["direction"]

    def tag(self, case: dict, k: int) -> str:
        return f"velocity_{case['direction'][1]}_{k + 1}"

    def run_trial(self, trial: Trial, prepared, out_dir: Path, hardware=None, progress=None) -> dict:
        from diagrams.experiments.velocity.report import RUNS
        from diagrams.experiments.velocity.simulation import PAPER_TABLE3_MM, run_velocity_kinematics

        s, direction = trial.scenario, trial.case["direction"]
        runs = []
        for mode, task, label in RUNS:
            run = run_velocity_kinematics(
                s.robot, direction, mode=mode, task=task, dt=s.dt, duration=s.duration
            )
            runs.append(
                {
                    "direction": direction,
                    "mode": mode,
                    "task": task,
                    "label": label,
                    "times_s": run.times.tolist(),
                    "positions_mm": (run.positions * 1000).tolist(),
                    "errors_mm": (run.errors * 1000).tolist(),
                    "max_abs_error_mm": float(abs(run.errors).max() * 1000),
                    "steps_at_limit": run.saturated_steps,
                }
            )
        paper = max(abs(e) for row in PAPER_TABLE3_MM[direction] for e in row[3:] if e is not None)
        closed = [r["max_abs_error_mm"] for r in runs if r["mode"] == "fixed_length"]
        return {
            "seed": trial.seed,
            "runs": runs,
            "closed_loop_max_error_mm": max(closed),
            "open_loop_max_error_mm": next(r["max_abs_error_mm"] for r in runs if r["mode"] == "paper"),
            "paper_max_error_mm": paper,
            "full_length": s.duration >= 4.0,
        }

    def judge(self, case: dict, metrics: dict) -> tuple[bool, str]:
        success = metrics["closed_loop_max_error_mm"] < metrics["paper_max_error_mm"]
        return success, "" if success else "closed-loop error at or above the paper's"

    def verdict(self, case: dict, metrics: dict) -> str:
        return f"closed loop {metrics['closed_loop_max_error_mm']:.3f} mm"

    def summarize(self, case: dict, results: list[dict], prepared) -> dict:
        return {key: value for key, value in results[0].items() if key != "seed"}

    def format_table(self, results: dict) -> str:
        from diagrams.experiments.velocity.report import format_table

        tables = [format_table(d, r["runs"]) for d, r in results.items() if r["full_length"]]
        return "\n\n".join(tables) or "(runs shorter than Table 3's 4 s: no table)"

    def after_batch(self, out: Path, payload: dict) -> None:
        from diagrams.experiments.velocity.report import plot, write_csv

        runs = [run for r in payload["results"].values() for run in r["runs"]]
        write_csv(out / "velocity_kinematics.csv", runs)
        plot(runs, out / "velocity_kinematics.png")

    def demo(self, out: Path, jobs: int, robot) -> tuple[dict, str]:
        from diagrams.batch import run_batch
        from diagrams.experiments.velocity.scenario import VelocityScenario

        scenario = VelocityScenario(dt=2e-3)
        if robot is not None:
            scenario.robot = robot
        cases = [{"direction": d} for d in DIRECTIONS]
        return run_batch(self, scenario, cases, 1, 0, out / "velocity", jobs=jobs)


EXPERIMENT = Velocity()
