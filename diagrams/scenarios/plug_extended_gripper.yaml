# The eye-in-hand rig with the gripper 6 cm further out on the tool plate (an extension bar), so that the
# D435i, whose depth starts at 0.11 m (its 424 x 240 stream), loses the plug's face 2.3 cm before the grasp
# instead of 8.2 cm (unplug's stroke goes on blind from there); the socket moved out with it, so that the
# tip works where it does with the default rig; and a longer retreat:
# the soft robot lags its command while it pulls against the receptacle's 3 N hold.
#   ckm plug --scenario diagrams/scenarios/plug_extended_gripper.yaml --task unplug --trials 5 --seed 1
# Measured (README, "Eye-in-hand"): unplug 4/5 in 17.1 s; plug-in is not ready on this rig.
robot:
  tools:
    gripper:
      xyz: [0.0, 0.0, 0.12]
socket_xyz: [0.43, 0.0, 0.52]
retreat: 0.12
