"""Writes docs/foxglove/plug.json, the Foxglove layout for a plug trial's flight log: the camera with its
annotations, the task's phase, the feature error, and the sliders' commands against their statuses.

    .venv/bin/python scripts/foxglove_layout.py [OUT.json]
"""

import sys
from pathlib import Path

import foxglove.layouts as fl

from ckm_drake import flight_log

OUT = Path(__file__).resolve().parents[1] / "docs" / "foxglove" / "plug.json"

TOPICS = (
    flight_log.COLOUR,
    flight_log.CALIBRATION,
    flight_log.ANNOTATIONS,
    "/task/phase",
    "/task/feature_error",
    flight_log.SLIDER_COMMAND,
    flight_log.SLIDER_STATUS,
    "/robot/valve",
)
"""The topics the layout reads (a test checks that a plug log has them)."""


def series(path: str, label: str) -> fl.PlotSeries:
    return fl.PlotSeries(value=path, label=label, enabled=True, timestamp_method="receiveTime")


def layout() -> fl.Layout:
    camera = fl.ImagePanel(
        title="camera0 (YOLO boxes, tracked box, tracking point)",
        config=fl.ImageConfig(
            image_mode=fl.ImageModeConfig(
                image_topic=flight_log.COLOUR,
                calibration_topic=flight_log.CALIBRATION,
                annotations={flight_log.ANNOTATIONS: fl.ImageAnnotationSettings(visible=True)},
                synchronize=False,
            )
        ),
    )
    phase = fl.StateTransitionsPanel(
        title="phase",
        config=fl.StateTransitionsConfig(
            paths=[fl.StateTransitionsSeries(value="/task/phase.phase", label="phase")]
        ),
    )
    error = fl.PlotPanel(
        title="feature error",
        config=fl.PlotConfig(
            paths=[
                series("/task/feature_error.du_px", "du [px]"),
                series("/task/feature_error.dv_px", "dv [px]"),
                series("/task/feature_error.dz_m", "dz [m]"),
                series("/task/feature_error.roll_rad", "roll [rad]"),
            ],
            show_legend=True,
        ),
    )
    sliders = fl.PlotPanel(
        title="sliders: set-point (solid) and status [m]",
        config=fl.PlotConfig(
            paths=[
                series(f"{flight_log.SLIDER_COMMAND}.setpoints_m[{k}]", f"set-point {k}") for k in range(9)
            ]
            + [series(f"{flight_log.SLIDER_STATUS}.positions_m[{k}]", f"status {k}") for k in range(9)]
            + [series("/robot/valve.valve", "valve")],
            show_legend=True,
        ),
    )

    def item(panel, proportion=1.0):
        return fl.SplitItem(proportion=proportion, content=panel)

    right = fl.SplitContainer(direction="column", items=[item(phase, 0.5), item(error), item(sliders)])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[item(camera, 1.2), item(right)]))


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else OUT
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(layout().to_json() + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
