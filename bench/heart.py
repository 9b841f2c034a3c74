"""Heart-tracking benchmark: wall time and real-time factor of a heart run, and the share of time spent
in rendering, detection, control and the plant (the rest of the simulator's time), with the camera
rendering whole frames (before) and only the heart's window (after), in one run.

Run: .venv/bin/python bench/heart.py [--points 42] [--duration 4]   (target: real-time factor >= 2)
"""

import argparse
import time

import numpy as np
from _profile import ACTUATION, print_parts, profile_parts

from ckm_drake.heart import centred_heart
from ckm_drake.servo import ImageToRobotMap
from diagrams.experiments.heart.experiment import build
from diagrams.experiments.heart.scenario import load_scenario
from diagrams.runner import make_simulator

PARTS = {
    "rendering": ["camera_sampler.py", "windowed_camera.py"],
    "image noise": ["image_noise.py"],
    "detection": ["laser_dot_detector.py", "laser_dot.py"],
    "control": ["eye_to_hand_servo.py", "heart_reference.py", *ACTUATION],
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--points", type=int, default=42)
    parser.add_argument("--duration", type=float, default=4.0, help="simulated seconds")
    args = parser.parse_args()
    intr = load_scenario().camera.intrinsics()
    # A map close to what the calibration finds (3.3e-4 m/px); the benchmark times, it does not score.
    image_map = ImageToRobotMap(np.diag([3.33e-4, -3.33e-4]), np.array([-0.1064, 0.0797]))
    points = centred_heart(args.points, (intr.cx, intr.cy))
    factors = {}
    for label, margin in (("whole frames", 0.0), ("heart window", 16.0)):
        scenario = load_scenario(text=f"{{render_margin: {margin}}}")

        def fresh_simulator(scenario=scenario):
            diagram, _ = build(scenario, seed=0, image_map=image_map, points=points, sink=lambda row: None)
            simulator = make_simulator(diagram, on_hardware=False)
            simulator.AdvanceTo(0.05)  # the first render (the renderer's set-up) outside the timing
            return simulator

        simulator = fresh_simulator()
        wall, shares, profiled = profile_parts(
            lambda simulator=simulator: simulator.AdvanceTo(0.05 + args.duration), PARTS
        )
        print(
            f"heart run ({label}, render_margin {margin:g} px), {args.points} points, {args.duration:.1f} s "
            f"simulated: {wall:.1f} s wall (profiled), real-time factor {args.duration / wall:.2f}"
        )
        print_parts(shares, profiled)
        simulator = fresh_simulator()
        t = time.perf_counter()
        simulator.AdvanceTo(0.05 + args.duration)
        wall = time.perf_counter() - t
        factors[label] = args.duration / wall
        print(f"  without the profiler: {wall:.1f} s wall, real-time factor {factors[label]:.2f}")
    print(f"speed-up of the window: {factors['heart window'] / factors['whole frames']:.2f}x")


if __name__ == "__main__":
    main()
