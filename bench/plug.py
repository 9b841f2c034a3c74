"""Eye-in-hand benchmark: wall time and real-time factor of a trial's first ``--duration`` simulated seconds
(by default the whole of a default plug-in trial; its first 8 s are the approach, detect and align, where
the camera renders colour and depth each frame, YOLO runs on every third and the tracker on each), and the
share of time spent in rendering, detection, tracking, control and the plant.

Run: .venv/bin/python bench/plug.py [--task plugin] [--duration 40] [--seed 1] [--compare YAML]
(--compare: the same with these scenario fields too, in the same run, and the ratio; e.g. a 320 x 240
colour stream: '{camera: {width: 320, height: 240, fx: 307.5, fy: 307.5, cx: 160.0, cy: 120.0}}')
"""

import argparse
import tempfile
import time
from pathlib import Path

from _profile import ACTUATION, print_parts, profile_parts

from diagrams.experiments.plug.experiment import load_model, run_trial
from diagrams.experiments.plug.scenario import DEFAULT_MODEL, load_scenario

PARTS = {
    "rendering": ["camera_sampler.py", "d435i_depth.py"],
    "image noise": ["image_noise.py"],
    "detection": ["yolo_detector.py", "yolo.py", "onnxruntime_inference_collection.py"],
    "tracking": ["target_tracker.py", "tracking_point.py", "target_measurement.py"],
    "control": ["plug_task_sequencer.py", "plug_task.py", "camera_twist_to_base.py", *ACTUATION],
    "scene": ["plug_retention.py", "pneumatic_gripper.py", "scene.py"],
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", choices=["unplug", "plugin"], default="plugin")
    parser.add_argument("--duration", type=float, default=40.0, help="simulated seconds (at most)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--compare", help="scenario YAML to time against the default in the same run")
    args = parser.parse_args()
    if not 0 < args.duration <= 600:
        parser.error(f"--duration = {args.duration}; allowed: 0 < duration <= 600 simulated seconds")
    factors = [time_trial(args, None)]
    if args.compare:
        factors.append(time_trial(args, args.compare))
        print(f"real-time factor with {args.compare}: {factors[1] / factors[0]:.2f}x the default's")


def time_trial(args, text: str | None) -> float:
    """Times the first ``args.duration`` s of a trial, profiled and plain; returns the plain real-time
    factor."""
    scenario = load_scenario(text=text)
    model = load_model(DEFAULT_MODEL, scenario)
    with tempfile.TemporaryDirectory() as tmp:

        def trial():
            return run_trial(scenario, args.task, args.seed, model, out_dir=Path(tmp), tag="bench",
                             max_time=args.duration)[0]  # fmt: skip

        trial()  # the first run outside the timing: numba compiles, the renderer and onnxruntime start
        wall, shares, profiled = profile_parts(trial, PARTS)
        t = time.perf_counter()
        result = trial()
        plain = time.perf_counter() - t
    simulated = result["sim_time_s"]
    print(
        f"{args.task} trial ({text or 'default scene'}), seed {args.seed}, {simulated:.1f} s simulated "
        f"(phase reached: {result['phase_reached']}): {wall:.1f} s wall (profiled), real-time factor "
        f"{simulated / wall:.2f}"
    )
    print_parts(shares, profiled)
    print(f"  without the profiler: {plain:.1f} s wall, real-time factor {simulated / plain:.2f}")
    return simulated / plain


if __name__ == "__main__":
    main()
