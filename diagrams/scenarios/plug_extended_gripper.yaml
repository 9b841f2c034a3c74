# The eye-in-hand rig with the gripper 6 cm further out on the tool plate (an extension bar), so that the
# D435i, whose depth starts at 0.11 m (its 424 x 240 stream), loses the plug's face 2.3 cm before the grasp
# instead of 8.2 cm (unplug's stroke goes on blind from there); the socket moved out with it, so that the
# tip works where it does with the default rig.
#   ckm plug --scenario diagrams/scenarios/plug_extended_gripper.yaml --task unplug --trials 20 --seed 1
# Measured (README, "Eye-in-hand", 2026-12-14): unplug 20/20 in 17.0 s here; plug-in cannot use this rig (the
# longer held plug hides the socket from the camera at the start: lost detection).
robot:
  tools:
    gripper:
      xyz: [0.0, 0.0, 0.12]
socket_xyz: [0.43, 0.0, 0.52]
