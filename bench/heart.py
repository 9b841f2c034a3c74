"""Heart-tracking benchmark: wall time and real-time factor of a heart run, and the share of time spent
in rendering, detection, control and the plant (the rest of the simulator's time).

Run: .venv/bin/python bench/heart.py [--points 42] [--duration 4]
"""

import argparse
import time

import numpy as np
from _profile import print_parts, profile_parts

from ckm_drake.heart import centred_heart
from ckm_drake.servo import ImageToRobotMap
from diagrams.experiments.heart.experiment import build
from diagrams.experiments.heart.scenario import load_scenario
from diagrams.runner import make_simulator

PARTS = {
    "rendering": ["camera_sampler.py"],
    "image noise": ["image_noise.py"],
    "detection": ["laser_dot_detector.py", "laser_dot.py"],
    "control": [
        "eye_to_hand_servo.py",
        "velocity_kinematics.py",
        "cable_mapper.py",
        "resolved_rates.py",
        "kinematics.py",
        "cables.py",
        "limits.py",
        "heart_reference.py",
        "slider_actuation.py",
        "slider_state_estimator.py",
    ],
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--points", type=int, default=42)
    parser.add_argument("--duration", type=float, default=4.0, help="simulated seconds")
    args = parser.parse_args()
    scenario = load_scenario()
    intr = scenario.camera.intrinsics()
    # A map close to what the calibration finds (3.3e-4 m/px); the benchmark times, it does not score.
    image_map = ImageToRobotMap(np.diag([3.33e-4, -3.33e-4]), np.array([-0.1064, 0.0797]))
    points = centred_heart(args.points, (intr.cx, intr.cy))

    def fresh_simulator():
        diagram, _ = build(scenario, seed=0, image_map=image_map, points=points, sink=lambda row: None)
        simulator = make_simulator(diagram, on_hardware=False)
        simulator.AdvanceTo(0.05)  # the first render (the renderer's set-up) outside the timing
        return simulator

    simulator = fresh_simulator()
    wall, shares, profiled = profile_parts(lambda: simulator.AdvanceTo(0.05 + args.duration), PARTS)
    print(
        f"heart run, {args.points} points, {args.duration:.1f} s simulated: {wall:.1f} s wall (profiled), "
        f"real-time factor {args.duration / wall:.2f}"
    )
    print_parts(shares, profiled)
    simulator = fresh_simulator()
    t = time.perf_counter()
    simulator.AdvanceTo(0.05 + args.duration)
    wall = time.perf_counter() - t
    print(f"without the profiler: {wall:.1f} s wall, real-time factor {args.duration / wall:.2f}")


if __name__ == "__main__":
    main()
