"""Campaign benchmark: the overhead per trial of `ckm campaign` (process start-up, scheduling, result
storage) on each engine, against the trials' own time: (jobs x campaign wall time - the sum of the
trials' wall times) / trials, as a share of a trial's mean wall time.

Run: .venv/bin/python bench/campaign.py [--trials 12] [--jobs 2] [--engines local,ray]
(target: under 5 % on the local engine)
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--trials", type=int, default=12, help="heart runs (42 points, the whole heart)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--engines", default="local,ray")
    parser.add_argument(
        "--scenario-text", default="", help="heart scenario fields (default: the whole heart)"
    )
    args = parser.parse_args()
    for engine in args.engines.split(","):
        with tempfile.TemporaryDirectory() as out:
            argv = [sys.executable, "-m", "diagrams.cli", "campaign", "heart", "--trials", str(args.trials),
                    "--jobs", str(args.jobs), "--engine", engine, "--out", out]  # fmt: skip
            argv += ["--scenario-text", args.scenario_text] if args.scenario_text else []
            t = time.perf_counter()
            subprocess.run(argv, check=True, capture_output=True)
            wall = time.perf_counter() - t
            trials = json.loads((Path(out) / "campaign.json").read_text())["trials"]
        own = [r["wall_s"] for r in trials]
        overhead = (args.jobs * wall - sum(own)) / len(own)
        print(
            f"{engine:5s}: {len(own)} trials on {args.jobs} processes in {wall:.1f} s; a trial's own time "
            f"{sum(own) / len(own):.1f} s; overhead {overhead:.2f} s a trial = "
            f"{100 * overhead / (sum(own) / len(own)):.1f} %"
        )


if __name__ == "__main__":
    main()
