"""Eye-in-hand benchmark: wall time and real-time factor of the first seconds of a plug-in trial (approach,
detect, align: the camera renders colour and depth and YOLO and the tracker run every frame), and the share
of time spent in rendering, detection, tracking, control and the plant.

Run: .venv/bin/python bench/plug.py [--task plugin] [--duration 6] [--seed 1]
"""

import argparse
import tempfile
import time
from pathlib import Path

from _profile import print_parts, profile_parts

from diagrams.cli import DEFAULT_MODEL
from diagrams.experiments.plug.experiment import load_model, run_trial
from diagrams.experiments.plug.scenario import load_scenario

PARTS = {
    "rendering": ["camera_sampler.py", "d435i_depth.py"],
    "image noise": ["image_noise.py"],
    "detection": ["yolo_detector.py", "yolo.py", "onnxruntime_inference_collection.py"],
    "tracking": ["target_tracker.py", "tracking_point.py", "target_measurement.py"],
    "control": [
        "plug_task_sequencer.py",
        "plug_task.py",
        "camera_twist_to_base.py",
        "velocity_kinematics.py",
        "cable_mapper.py",
        "resolved_rates.py",
        "kinematics.py",
        "cables.py",
        "limits.py",
        "slider_actuation.py",
        "slider_state_estimator.py",
    ],
    "scene": ["plug_retention.py", "pneumatic_gripper.py", "scene.py"],
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", choices=["unplug", "plugin"], default="plugin")
    parser.add_argument("--duration", type=float, default=8.0, help="simulated seconds")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    scenario = load_scenario()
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
        f"{args.task} trial, seed {args.seed}, {simulated:.1f} s simulated (phase reached: "
        f"{result['phase_reached']}): {wall:.1f} s wall (profiled), real-time factor {simulated / wall:.2f}"
    )
    print_parts(shares, profiled)
    print(f"without the profiler: {plain:.1f} s wall, real-time factor {simulated / plain:.2f}")


if __name__ == "__main__":
    main()
