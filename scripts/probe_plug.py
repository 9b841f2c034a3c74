"""Logs one simulated plug trial's truth every control period, beside what the robot knows: the jaws' error
in the plug's grasp frame H (true, and as the slider estimate has it), the tracker's measurement beside the
true depth of the plug's or socket's tracking point, the task's phase and approach ratio, the insertion.
The trial's own CSV logs only what the robot knows, plus insertion and grasp; this is what found the
stroke's and the jams' causes.

Run: .venv/bin/python scripts/probe_plug.py unplug 3 [--scenario YAML] [--out DIR] [--frames T ...]
    [--contacts]
Writes DIR/probe_{task}_{seed}.csv (default DIR: out/probe) and prints the stroke's summary; with
``--contacts`` also DIR/contacts_{task}_{seed}.txt: every 0.1 s from the stroke on, the plug's pose in the
receptacle frame R and each of its contact pairs (the geometries, the point and normal in R, the depth, the
force on the plug in R): what found the jams' corners.
"""

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np
from pydrake.math import RollPitchYaw

sys.path.insert(0, str(Path(__file__).parent.parent))
from ckm_drake.images import image_to_rgb  # noqa: E402
from diagrams.experiments.plug.experiment import load_model, run_trial  # noqa: E402
from diagrams.experiments.plug.scenario import (
    DEFAULT_MODEL,  # noqa: E402
    load_scenario,  # noqa: E402
)
from diagrams.experiments.plug.scene import X_PH  # noqa: E402
from diagrams.experiments.plug.trial import X_TC, X_TG, target_offset  # noqa: E402

COLUMNS = [
    "t",
    "phase",
    "ratio",
    "jaw_x",
    "jaw_y",
    "jaw_z",
    "est_x",
    "est_y",
    "est_z",
    "angle_deg",
    "depth_m",
    "true_depth_m",
    "source",
    "found",
    "insertion_m",
    "grasp",
    "plug_x",
    "plug_y",
    "plug_tilt_deg",
    "pad_turn_deg",
    "limits",
    "contact_axial_n",
    "contact_lateral_n",
    "hold_n",
]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("task", choices=["unplug", "plugin"])
    p.add_argument("seed", type=int)
    p.add_argument("--scenario")
    p.add_argument("--out", default="out/probe")
    p.add_argument(
        "--frames", type=float, nargs="*", default=[], help="save the camera's image at these times [s]"
    )
    p.add_argument("--contacts", action="store_true", help="log the plug's contact pairs from the stroke on")
    args = p.parse_args()
    try:
        scenario = load_scenario(args.scenario)
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as e:
        p.error(str(e).splitlines()[0])  # exit 2, one line, before any work
    X_TG_, X_TC_ = X_TG(scenario), X_TC(scenario)
    offset = target_offset(scenario, args.task)
    rows = []
    frames = sorted(args.frames)
    contact_log = (out / f"contacts_{args.task}_{args.seed}.txt").open("w") if args.contacts else None
    last_logged = [-np.inf]

    def probe(diagram, context, scene) -> None:
        plant, station = scene.plant, diagram.GetSubsystemByName("station")
        tracker = diagram.GetSubsystemByName("camera0.tracker")
        pc = plant.GetMyContextFromRoot(context)
        X_WPlug, X_PlugH = plant.EvalBodyPoseInWorld(pc, scene.plug), X_PH(scene.params)
        X_WH_in = scene.X_WR @ X_PlugH  # the plug's grasp frame where it ends fully in
        # unplug: the plug's grasp frame where it is; plug-in: where it ends fully in
        X_WH = X_WPlug @ X_PlugH if args.task == "unplug" else X_WH_in
        X_WT = station.GetOutputPort("robot.X_WT").Eval(station.GetMyContextFromRoot(context))
        X_WG = plant.CalcRelativeTransform(pc, plant.world_frame(), plant.GetFrameByName("gripper"))
        X_HG, X_HG_est = X_WH.inverse() @ X_WG, X_WH.inverse() @ X_WT @ X_TG_
        X_WC = X_WG @ X_TG_.inverse() @ X_TC_
        target = X_WH.multiply([0.0, 0.0, offset]) if args.task == "unplug" else scene.X_WR.translation()
        state = diagram.GetOutputPort("task_state").Eval(context)
        m = tracker.GetOutputPort("target").Eval(tracker.GetMyContextFromRoot(context))
        if frames and context.get_time() >= frames[0] - 1e-9:
            image = station.GetOutputPort("camera0.rgb_image").Eval(station.GetMyContextFromRoot(context))
            name = out / f"frame_{args.task}_{args.seed}_{frames.pop(0):.2f}.png"
            cv2.imwrite(str(name), cv2.cvtColor(image_to_rgb(image), cv2.COLOR_RGB2BGR))
            print(f"{name.name}: tracker found {m.found} at {np.round(m.pixel, 1)} px, Z {m.depth:.4f}, "
                  f"box {np.round(m.box, 1)}, measured at {m.time:.3f} s")  # fmt: skip
        vk = diagram.GetSubsystemByName("control.velocity_kinematics")
        q = vk.GetOutputPort("configuration").Eval(vk.GetMyContextFromRoot(context))
        near = vk.limits.flat_values(q) > -1e-4  # the limits the estimate is on (or within a hair of)
        on = ";".join(
            f"{c.module}:{c.name}" for c, hit in zip(vk.limits.constraints, near, strict=True) if hit
        )
        # the slots' and face's contact force on the plug, in R (axial: out of the wall), and the hold's
        logging = (
            contact_log is not None and int(state.phase) >= 3 and context.get_time() - last_logged[0] >= 0.1
        )
        if logging:
            last_logged[0] = context.get_time()
            X_RP = scene.X_WR.inverse() @ X_WPlug
            contact_log.write(
                f"t {context.get_time():.3f} phase {int(state.phase)} insertion "
                f"{diagram.GetOutputPort('truth.insertion_depth').Eval(context)[0] * 1e3:.2f} mm, X_RP "
                f"{np.round(X_RP.translation() * 1e3, 3)} mm, rpy "
                f"{np.round(np.degrees(X_RP.rotation().ToRollPitchYaw().vector()), 2)} deg\n"
            )
        F_W = np.zeros(3)
        contacts = plant.get_contact_results_output_port().Eval(pc)
        for k in range(contacts.num_point_pair_contacts()):
            info = contacts.point_pair_contact_info(k)
            sign = (info.bodyB_index() == scene.plug.index()) - (info.bodyA_index() == scene.plug.index())
            F_W += sign * info.contact_force()
            if logging and sign:
                log_pair(contact_log, plant, pc, info, sign, scene.X_WR)
        if logging:
            contact_log.flush()  # kept if the run is cut short
        F_R = scene.X_WR.rotation().inverse() @ F_W
        retention = scene.retention
        rc = retention.GetMyContextFromRoot(context)
        v_axis = plant.EvalBodySpatialVelocityInWorld(
            pc, scene.plug
        ).translational() @ scene.X_WR.rotation().col(2)
        hold = -retention.GetOutputPort("damping").Eval(rc)[0] * v_axis
        angle = np.degrees(X_HG.rotation().ToAngleAxis().angle())
        # the plug where it is: in its pose fully in the socket (lateral, tilt), and turned in the pads
        X_in = X_WH_in.inverse() @ X_WPlug @ X_PlugH
        pad_turn = np.degrees(RollPitchYaw((X_WG.inverse() @ X_WPlug @ X_PlugH).rotation()).vector()[1])
        rows.append(
            [context.get_time(), int(state.phase), state.approach_ratio, *X_HG.translation(),
             *X_HG_est.translation(), angle, m.depth, X_WC.inverse().multiply(target)[2], m.depth_source,
             int(m.found), diagram.GetOutputPort("truth.insertion_depth").Eval(context)[0],
             diagram.GetOutputPort("truth.grasp").Eval(context)[0], *X_in.translation()[:2],
             np.degrees(X_in.rotation().ToAngleAxis().angle()), pad_turn, on,
             F_R[2], np.hypot(F_R[0], F_R[1]), hold]
        )  # fmt: skip

    result, _ = run_trial(scenario, args.task, args.seed, load_model(DEFAULT_MODEL, scenario), out_dir=out,
                          tag=f"trial_{args.task}_{args.seed}", probe=probe)  # fmt: skip
    if contact_log is not None:
        contact_log.close()
    path = out / f"probe_{args.task}_{args.seed}.csv"
    with path.open("w") as f:
        f.write(",".join(COLUMNS) + "\n")
        for r in rows:
            f.write(",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in r) + "\n")
    print(f"{args.task} seed {args.seed}: {'success' if result['success'] else result['reason']}; {path}")
    for phase in (3, 4):  # the stroke's start and end, and the grip's
        at = [r for r in rows if r[1] == phase]
        for r in at[:1] + at[-1:]:
            print(f"  phase {phase} t {r[0]:6.2f}: jaws in H {np.round(np.array(r[3:6]) * 1e3, 2)} mm, "
                  f"estimate {np.round(np.array(r[6:9]) * 1e3, 2)} mm, ratio {r[2]:.3f}, "
                  f"Z {r[10]:.4f} (true {r[11]:.4f}, {r[12]})")  # fmt: skip


def log_pair(f, plant, plant_context, info, sign: int, X_WR) -> None:
    """One contact pair's line: the geometries, the point and normal in R, the depth, the force on the plug
    in R (``sign``: +1 when the plug is body B, -1 when it is A)."""
    inspector = plant.get_geometry_query_input_port().Eval(plant_context).inspector()
    pair, R_RW = info.point_pair(), X_WR.rotation().inverse()
    f.write(
        f"   {inspector.GetName(pair.id_A)} | {inspector.GetName(pair.id_B)}: p_R "
        f"{np.round(X_WR.inverse().multiply(info.contact_point()) * 1e3, 2)} mm, n "
        f"{np.round(R_RW @ pair.nhat_BA_W, 3)}, depth {pair.depth * 1e3:.3f} mm, F on plug "
        f"{np.round(sign * (R_RW @ info.contact_force()), 3)} N\n"
    )


if __name__ == "__main__":
    main()
