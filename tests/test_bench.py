"""Every benchmark in bench/ still runs, at its smallest setting (CKM_BENCH_SMOKE=1 and short options):
none rots unnoticed. Timing is the benchmarks' own business; these tests judge none."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).parent.parent / "bench"
HEART_SHORT = (
    "{heart_duration: 12.0, first_points: 2, approach_time: 0.2, calibration_offsets: [-0.01, 0.01],"
    " calibration_settle: 0.3}"
)
SMALLEST = {
    "campaign.py": ["--trials", "1", "--jobs", "1", "--engines", "local", "--scenario-text", HEART_SHORT],
    "control.py": [],
    "equilibrium.py": [],
    "firmware_size.py": [],
    "flight_log.py": ["--duration", "2.5"],
    "heart.py": ["--duration", "0.2"],
    "kinematics.py": [],
    "perception.py": [],
    "plant.py": [],
    "plug.py": ["--duration", "0.5"],
    "plug_start.py": ["--scenario", "SCENARIO"],
    "serial_link.py": ["--seconds", "0.3", "--commands", "5"],
}
"""Each benchmark's smallest setting; a new benchmark must add its own."""


def test_every_benchmark_has_a_smallest_setting():
    assert sorted(p.name for p in BENCH.glob("[!_]*.py")) == sorted(SMALLEST)


@pytest.mark.parametrize("name", sorted(SMALLEST))
def test_the_benchmark_runs(name, tmp_path):
    argv = [str(tmp_path / "start.yaml") if a == "SCENARIO" else a for a in SMALLEST[name]]
    (tmp_path / "start.yaml").write_text("start_distance: 0.13\n")  # the reachable start: a short search
    env = dict(os.environ, CKM_BENCH_SMOKE="1")
    r = subprocess.run([sys.executable, str(BENCH / name), *argv], capture_output=True, text=True, env=env,
                       cwd=tmp_path, timeout=600)  # fmt: skip
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert r.stdout.strip(), f"{name} printed no figure"
    assert "Traceback" not in r.stderr
