# The heart-tracking experiment (paper section 3.3) with every default spelled out (a test ties this file
# to HeartScenario). ckm heart --scenario diagrams/scenarios/heart.yaml, or override one field:
# --scenario-text '{gain: 3.0}'. station.backend: simulated | emulator | robot (--hardware sets it).
station:
  backend: simulated
  port: ''
  camera: ''
  parked: false
  estimate: equilibrium
  emulator: python
robot:
  modules:
  - length: 0.17
    cable_offset: 0.02
    cable_angles_deg: [90.0, 210.0, 330.0]
    spring_angles_deg: [30.0, 150.0, 270.0]
    num_plates: 5
    plate_radius: 0.03
    plate_thickness: 0.004
    plate_mass: 0.02
  - length: 0.17
    cable_offset: 0.02
    cable_angles_deg: [90.0, 210.0, 330.0]
    spring_angles_deg: [30.0, 150.0, 270.0]
    num_plates: 5
    plate_radius: 0.03
    plate_thickness: 0.004
    plate_mass: 0.02
  - length: 0.17
    cable_offset: 0.02
    cable_angles_deg: [90.0, 210.0, 330.0]
    spring_angles_deg: [30.0, 150.0, 270.0]
    num_plates: 5
    plate_radius: 0.03
    plate_thickness: 0.004
    plate_mass: 0.02
  connector_lengths: [0.07, 0.09]
  connector_turns_deg: [180.0, 180.0]
  limits:
    max_bending_deg: 90.0
    spring_travel: 0.02
    min_length: 0.15
    max_length: 0.19
  sliders:
    travel: 0.03
    home_offsets: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  tools:
    laser:
      xyz: [0.0, 0.0, 0.04]
      rpy_deg: [0.0, 0.0, 0.0]
    camera:
      xyz: [0.035, 0.0, 0.025]
      rpy_deg: [0.0, 0.0, 0.0]
    gripper:
      xyz: [0.0, 0.0, 0.06]
      rpy_deg: [0.0, 0.0, 0.0]
  physical:
    spring_rate: 2000.0
    cable_stiffness: 50000.0
    pretension: 30.0
    cross_mass: 0.003
    payload_mass: 0.03
    payload_offset: 0.02
plant:
  mode: tendon
  time_step: 0.002
  gravity: true
  joint_damping: 0.1
  cable_damping: 1000.0
  slider_mass: 0.15
  slider_kp: 1000000.0
  slider_kd: 1000.0
  robot_file: ''
  spring_rate_scale: 1.0
  payload_scale: 1.0
camera:
  width: 640
  height: 480
  fx: 615.0
  fy: 615.0
  cx: 320.0
  cy: 240.0
  fps: 30.0
  noise_std: 3.0
  seed: 0
  parent_frame: world
  xyz: [0.0, 0.0, 0.0]
  rpy_deg: [180.0, 0.0, 0.0]
  near: 0.02
  far: 5.0
  depth: false
  depth_min_range: 0.28
  depth_max_range: 3.0
  depth_fx: 0.0
  render_window: []
laser_to_screen: 0.15
camera_to_screen: 0.23
heart_duration: 12.0
approach_time: 2.0
first_points: 0
gain: 4.0
controller: planar_map
posture_gain: 1.0
reference: path
servo_rate: 30.0
control_rate: 100.0
slider_max_rate: 0.05
calibration_offsets: [-0.012, 0.0, 0.012]
calibration_settle: 1.0
render_margin: 16.0
meshcat_publish_period: 0.06666666666666667
