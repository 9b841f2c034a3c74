"""The breakdown the experiment benchmarks share: a call's wall time under cProfile and the share of it spent
in each part (a part is a list of source files; the rest is the plant, SceneGraph and the framework).

A part's time is its files' own time (cProfile's tottime): pybind11 calls are not profiled apart, so the C++
work a function starts (a render, an onnxruntime session) counts in it, while a Python system that the
framework evaluates meanwhile (an input port's source) counts in its own part."""

import cProfile
import pstats
import time

ACTUATION = [
    "velocity_kinematics.py",
    "cable_mapper.py",
    "resolved_rates.py",
    "kinematics.py",
    "cables.py",
    "limits.py",
    "slider_actuation.py",
    "slider_state_estimator.py",
]
"""The shared actuation chain's files (velocity kinematics to the sliders), in every experiment's control."""


def profile_parts(run, parts: dict[str, list[str]]) -> tuple[float, dict[str, float], float]:
    """Runs ``run()`` profiled; returns (its wall time, seconds per part, all profiled seconds). The
    shares are of the profiled time (the profiler slows the Python parts more than the C++ ones)."""
    profile = cProfile.Profile()
    t = time.perf_counter()
    profile.enable()
    run()
    profile.disable()
    wall = time.perf_counter() - t
    stats = pstats.Stats(profile).stats

    shares = {part: 0.0 for part in parts}
    for (filename, _, _), (_, _, tottime, _, _) in stats.items():
        for part, files in parts.items():
            if any(filename.endswith("/" + f) for f in files):
                shares[part] += tottime
    return wall, shares, sum(v[2] for v in stats.values())


def print_parts(shares: dict[str, float], profiled: float) -> None:
    for part, seconds in shares.items():
        print(f"  {part:12s} {seconds:6.2f} s  {100 * seconds / profiled:5.1f} %")
    rest = profiled - sum(shares.values())
    print(
        f"  {'plant+rest':12s} {rest:6.2f} s  {100 * rest / profiled:5.1f} %  (MultibodyPlant/SAP step, "
        "SceneGraph, framework)"
    )
