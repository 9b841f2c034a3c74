"""Where plug-in's grasp jitter puts the blade tips, and what the camera sees of it: per seed, the plug's
offset in the jaws, the tips' and the plug face's offset in the receptacle frame R once the jaws are home
(y: along the slots, where a blade's 1.5 mm corner chamfer and 0.35 mm clearance catch), and how far the held
plug's silhouette edge moves in the image for a millimetre of offset along the pads and for the 2-degree
pivot, each of which moves the tips about as far.

Run: .venv/bin/python scripts/grasp_offsets.py [--seeds N] [--scenario YAML]   (a few seconds; no simulation)
"""

import argparse
import sys
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

sys.path.insert(0, str(Path(__file__).parent.parent))
from ckm_drake.socket_plug import BLADE_LENGTH  # noqa: E402
from diagrams.experiments.plug.experiment import held_plug_mask  # noqa: E402
from diagrams.experiments.plug.scenario import load_scenario  # noqa: E402
from diagrams.experiments.plug.scene import R_PH, X_PH  # noqa: E402
from diagrams.experiments.plug.trial import draw_trial  # noqa: E402


def right_edge(mask: np.ndarray) -> np.ndarray:
    """Per image row, the silhouette's last column (-1 where the row has none)."""
    last = mask.shape[1] - 1 - np.argmax(mask[:, ::-1], axis=1)
    return np.where(mask.any(axis=1), last, -1)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20, help="seeds 1..N (1 to 1000)")
    p.add_argument("--scenario")
    args = p.parse_args()
    if not 1 <= args.seeds <= 1000:
        p.error(f"--seeds = {args.seeds}; allowed: 1 to 1000")  # exit 2, one line, before any work
    try:
        scenario = load_scenario(args.scenario)
    except (OSError, ValueError) as e:
        p.error(str(e).splitlines()[0])
    X_HP = X_PH(scenario.socket).inverse()
    tip, face = np.array([0.0, 0.0, -BLADE_LENGTH]), np.zeros(3)

    def in_R(X_GH, p_P):  # the point's offset from where it would be at the nominal grip, in R [mm]
        return R_PH.multiply((X_GH @ X_HP).multiply(p_P) - X_HP.multiply(p_P)) * 1e3

    print("seed | offset in the jaws (x, z) mm, pivot deg | tips in R (y: along the slots) mm | face in R mm")
    for seed in range(1, args.seeds + 1):
        X_GH = draw_trial(scenario, "plugin", seed).X_GH_held
        pivot = np.degrees(RollPitchYaw(X_GH.rotation()).vector()[1])
        x, _, z = X_GH.translation() * 1e3
        print(f"{seed:4d} | {x:5.2f} {z:5.2f}, {pivot:5.2f} | {np.round(in_R(X_GH, tip), 2)} | "
              f"{np.round(in_R(X_GH, face), 2)}")  # fmt: skip
    cam = scenario.camera
    nominal = right_edge(held_plug_mask(scenario, cam, margin_px=0))
    for label, X_GH in (
        ("1 mm along the pads", RigidTransform([1e-3, 0.0, 0.0])),
        ("2 degrees of pivot", RigidTransform(RollPitchYaw(0.0, np.radians(2.0), 0.0), [0.0, 0.0, 0.0])),
    ):
        edge = right_edge(held_plug_mask(scenario, cam, margin_px=0, X_GH=X_GH))
        both = (edge >= 0) & (nominal >= 0)
        shift = (edge - nominal)[both]
        lo, hi, median = shift.min(), shift.max(), np.median(shift)
        print(f"{label}: tips {in_R(X_GH, tip)[1]:+.2f} mm along the slots; the silhouette's edge moves "
              f"{median:+.1f} px (median over rows; {lo:+d} to {hi:+d})")  # fmt: skip


if __name__ == "__main__":
    main()
