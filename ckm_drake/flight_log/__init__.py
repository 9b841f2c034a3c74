"""The flight recorder's file: one MCAP file per trial, written by ``writer.py`` (Foxglove's SDK) and read
back by ``reader.py`` (the ``mcap`` package). Topic names and what each holds: ``docs/flight_recorder.md``.

Times: every message's log time is the diagram's clock [ns] (simulated time, or the hardware diagram's
wall clock from its start); JSON messages also carry that time exactly as the float ``t`` [s], so that a
replay finds the very instants the run's events had.
"""

COLOUR = "/camera0/color"
DEPTH = "/camera0/depth"
CALIBRATION = "/camera0/calibration"
ANNOTATIONS = "/camera0/annotations"
SLIDER_STATUS = "/robot/slider_status"
SLIDER_COMMAND = "/robot/slider_command"
RUN = "run"
"""The metadata record that says what ran: experiment, case, seed, periods, code version, command line."""
