"""Flight recorder benchmark: what logging adds to a simulated plug trial's wall time, and the log's size.

Times the first ``--duration`` simulated seconds of an unplug trial without a log and with one (lossless
PNG colour, or ``--colour jpeg``), alternately, ``--repeats`` times each, and prints the medians of the
wall time (each run too, and the median of each logged run against the plain one before it) and of the
process's CPU time, the overhead (target: at most 5 %) and the log's size per camera frame and per
simulated second. ``--whole``
also runs a whole trial with its log and prints the file's size and the trial's simulated length.

Run: .venv/bin/python bench/flight_log.py [--duration 10] [--repeats 3] [--colour png] [--whole]
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from _timing import SMOKE, size

from ckm_drake import flight_log
from ckm_drake.flight_log.reader import FlightLog
from diagrams.experiments.plug import EXPERIMENT
from diagrams.experiments.plug.experiment import load_model, run_trial
from diagrams.experiments.plug.scenario import DEFAULT_MODEL, load_scenario
from diagrams.experiments.plug.trial import adopt_starts


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--colour", choices=["png", "jpeg"], default="png")
    parser.add_argument("--whole", action="store_true", help="also a whole trial's log size")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    duration = args.duration
    if not 0 < duration <= 120:
        parser.error(f"--duration = {duration}; allowed: 0 < duration <= 120 simulated seconds")
    scenario = load_scenario()
    adopt_starts(EXPERIMENT.prepare(scenario) or {})
    model = load_model(DEFAULT_MODEL, scenario)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)

        def trial(log, tag="bench", max_time=duration):
            t, cpu = time.perf_counter(), time.process_time()
            result, _ = run_trial(
                scenario, "unplug", args.seed, model, out_dir=out, tag=tag, max_time=max_time, log=log
            )
            return time.perf_counter() - t, time.process_time() - cpu, result

        trial(None)  # numba compiles, the renderer and onnxruntime start
        plain, logged = [], []
        for _ in range(size(args.repeats, 1)):
            plain.append(trial(None)[:2])
            logged.append(trial(args.colour)[:2])
        a, b = (statistics.median(w for w, _ in runs) for runs in (plain, logged))
        ca, cb = (statistics.median(c for _, c in runs) for runs in (plain, logged))
        # each logged run against the plain one just before it: the machine's drift cancels
        paired = statistics.median(100 * (w / p - 1) for (p, _), (w, _) in zip(plain, logged, strict=True))
        log = FlightLog(out / "bench.mcap")
        frames = log.count(flight_log.COLOUR)
        nbytes = (out / "bench.mcap").stat().st_size
        print(f"unplug seed {args.seed}, first {duration:g} simulated s, {size(args.repeats, 1)} runs each:")
        print(f"  without a log {a:6.2f} s, with a {args.colour} log {b:6.2f} s: {100 * (b / a - 1):+.1f} %")
        each = "; ".join(", ".join(f"{w:.2f}" for w, _ in runs) for runs in (plain, logged))
        print(f"    each run: {each} s; pair by pair {paired:+.1f} % (median)")
        print(f"  CPU time (all threads) {ca:6.2f} s and {cb:6.2f} s: {100 * (cb / ca - 1):+.1f} %")
        per_frame = nbytes / max(frames, 1) / 1e3
        print(f"  log {nbytes / 1e6:.1f} MB: {frames} camera frames, {per_frame:.0f} kB a frame, "
              f"{nbytes / duration / 1e6:.2f} MB per simulated second")  # fmt: skip
        if args.whole and not SMOKE:
            wall, _, result = trial(args.colour, tag="whole", max_time=None)
            nbytes = (out / "whole.mcap").stat().st_size
            frames = FlightLog(out / "whole.mcap").count(flight_log.COLOUR)
            print(f"  a whole trial ({result['phase_reached']}, {result['sim_time_s']:.1f} simulated s, "
                  f"{frames} frames): {nbytes / 1e6:.0f} MB, {wall:.0f} s wall")  # fmt: skip


if __name__ == "__main__":
    main()
