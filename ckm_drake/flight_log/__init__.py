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
DROPPED = "/camera0/dropped"
"""A frame not logged: on the wall clock the encoder was behind (the count so far)."""
FRAME = "/camera0/frame"
"""Each frame's log and image times (JSON), and the CRC-32 of the RGB pixels the run saw."""
SLIDER_STATUS = "/robot/slider_status"
SLIDER_COMMAND = "/robot/slider_command"
RUN = "run"
"""The metadata record that says what ran: experiment, case, seed, periods, code version, command line."""
CAMERA = "camera0"
"""The metadata record of a simulated camera whose noise the log leaves out: ``colour`` 'rendered' (the
image before the noise), ``noise_std`` and ``noise_seed`` (``ckm_drake.image_noise.ColourNoise``)."""
