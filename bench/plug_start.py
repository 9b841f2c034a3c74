"""Plug experiment's start: the time to solve it (the IK searched centimetre by centimetre from
``start_distance`` towards the socket) in a process that has no stored start, and to read it back from the
disk cache (``diagrams/solve_cache.py``) in a new one; the two must give the same start, bit for bit.

Run: .venv/bin/python bench/plug_start.py [--scenario YAML]
(uses an empty cache folder of its own; each part runs in a fresh process)
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

CHILD = """
import json, sys, time
from diagrams.experiments.plug.trial import nominal_start
from diagrams.experiments.plug.scenario import load_scenario
s = load_scenario(sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] else None)
t0 = time.perf_counter()
q, d = nominal_start(s)
print(json.dumps({"seconds": time.perf_counter() - t0, "q": q.tolist(), "distance": d}))
"""


def run(cache: str, scenario: str) -> dict:
    env = dict(os.environ, CKM_DRAKE_CACHE=cache)
    command = [sys.executable, "-c", CHILD, scenario]
    child = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, text=True)
    try:
        out, _ = child.communicate()
    finally:  # a stop signal (raised here by the handlers) ends the child too: no process left behind
        if child.poll() is None:
            child.kill()
            child.wait()
    if child.returncode:
        raise SystemExit(f"the start's process failed (exit {child.returncode})")
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenario", default="")
    args = parser.parse_args()
    from diagrams.experiments.plug.scenario import load_scenario
    from diagrams.signals import Stopped, install_stop_handlers

    try:
        load_scenario(args.scenario or None)
    except (OSError, ValueError) as e:
        parser.error(str(e).splitlines()[0])  # exit 2, one line, before any work
    install_stop_handlers()
    try:
        with tempfile.TemporaryDirectory() as cache:
            start = time.perf_counter()
            cold = run(cache, args.scenario)
            warm = run(cache, args.scenario)
            total = time.perf_counter() - start
    except Stopped as e:
        raise SystemExit(f"stopped by {e}: nothing measured") from None
    same = cold["q"] == warm["q"] and cold["distance"] == warm["distance"]
    print(f"start at {cold['distance']:.3f} m from the socket")
    print(f"solved (no stored start): {cold['seconds']:.1f} s")
    print(f"read back (a new process): {warm['seconds'] * 1e3:.1f} ms")
    print(f"the same start bit for bit: {same}   (both processes with imports: {total:.1f} s)")


if __name__ == "__main__":
    main()
