"""Eye-in-hand unplug and plug-in (paper section 3.4, Table 5): the experiment's declaration for the
registry."""

from pathlib import Path

from diagrams.experiments.base import Experiment, Trial

TASKS = ("unplug", "plugin")

_models: dict = {}


def _model(scenario):
    """The scenario's detector, loaded once per process, model and threshold (it is deterministic: a trial's
    result does not depend on which trials its process ran before)."""
    from diagrams.experiments.plug.experiment import load_model

    key = (str(scenario.model_path), scenario.detector_threshold)
    if key not in _models:
        _models[key] = load_model(scenario.model_path, scenario)
    return _models[key]


class Plug(Experiment):
    name = "plug"
    help = "eye-in-hand unplug and plug-in, simulated (section 3.4, Table 5)"
    scenario = "diagrams.experiments.plug.scenario:PlugScenario"
    json_name = "plug.json"
    payload_name = "eye_in_hand_plug"
    files = "*_trial*.csv/.png/.html/.mcap"
    output_globs = ("unplug_trial*", "plugin_trial*", "teensy.log")
    success_means = "the task done, judged from the plant's end state"
    campaign_metrics = ("time_s", "max_insertion_mm", "estimate_error.tip_rms_mm", "real_time_factor")
    defaults_text = "the PlugScenario's values"
    logs = True

    def add_options(self, parser, campaign: bool) -> None:
        parser.add_argument(
            "--task", choices=[*TASKS, "both"], default="both", help="the task (default both)"
        )
        parser.add_argument(
            "--model", help="the ONNX detector (scenario field detector_model; default: shipped)"
        )

    def cases(self, args) -> list[dict]:
        return [{"task": t} for t in (TASKS if args.task == "both" else [args.task])]

    def apply_options(self, args, scenario) -> None:
        if args.model is not None:
            from diagrams.checks import existing_file

            if existing_file("--model", args.model).suffix != ".onnx":
                raise ValueError(f"--model {args.model}: allowed: an ONNX model (.onnx)")
            scenario.detector_model = args.model

    def label(self, case: dict) -> str:
        return case["task"]

    def check_before_start(self, scenario) -> None:
        from diagrams.experiments.plug.trial import nominal_start

        _model(scenario)  # the model against the classes and input it is used with
        nominal_start(scenario)  # the socket must be reachable

    def prepare(self, scenario, hardware=None, progress=None):
        from diagrams.experiments.plug.trial import nominal_start, solved_starts

        nominal_start(scenario)
        return solved_starts()  # the workers use these, not a search of their own

    def payload_extra(self, scenario, prepared) -> dict:
        return {"model": str(scenario.model_path)}

    def run_trial(self, trial: Trial, prepared, out_dir: Path, hardware=None, progress=None) -> dict:
        from diagrams import runner
        from diagrams.experiments.plug.experiment import log_inputs
        from diagrams.experiments.plug.experiment import run_trial as run_plug_trial
        from diagrams.experiments.plug.report import plot_trial
        from diagrams.experiments.plug.trial import adopt_starts

        s = trial.scenario
        adopt_starts(prepared or {})
        task = trial.case["task"]
        record = trial.record and hardware is None
        result, data = run_plug_trial(
            s,
            task,
            trial.seed,
            _model(s),
            out_dir=out_dir,
            tag=trial.tag,
            record=record,
            hardware=hardware,
            log=trial.log,
        )
        if record:
            plot_trial(
                out_dir / f"{trial.tag}.png",
                data,
                runner.log_columns(log_inputs()),
                f"{task}, seed {trial.seed}",
            )
        return result

    def replay(self, log, scenario, out: Path) -> Path:
        from diagrams.experiments.plug.experiment import replay_trial
        from diagrams.experiments.plug.trial import adopt_starts
        from diagrams.flight.replay import end_time, replay_inputs

        adopt_starts(self.prepare(scenario) or {})
        return replay_trial(scenario, log.run, replay_inputs(log), _model(scenario), out, end_time(log))

    def judge(self, case: dict, metrics: dict) -> tuple[bool, str]:
        return bool(metrics["success"]), metrics["reason"]

    def summarize(self, case: dict, results: list[dict], prepared) -> dict:
        from diagrams.experiments.plug.report import summarize

        return {"trials_run": results, **summarize(case["task"], results)}

    def format_table(self, results: dict) -> str:
        from diagrams.experiments.plug.report import format_table

        return format_table(results)

    def demo(self, out: Path, jobs: int, robot) -> tuple[dict, str]:
        """One trial of each task in the default scene (``ckm plug --trials 5`` for Table 5's n)."""
        from diagrams.batch import run_batch
        from diagrams.experiments.plug.scenario import load_scenario

        scenario = load_scenario()  # its own tool mounts (the camera toed in), unless --robot says
        if robot is not None:
            scenario.robot = robot
        cases = [{"task": t} for t in TASKS]
        payload, text = run_batch(self, scenario, cases, 1, 1, out / "plug", record=True, jobs=jobs)
        return payload, f"== eye-in-hand (Table 5)\n{text}"


EXPERIMENT = Plug()
