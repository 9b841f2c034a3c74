# A robot unlike the eye-in-hand model: softer springs, a heavier tool, home offsets off by up to 0.9 mm,
# the camera's mount 2 mm and 1 degree off. `ckm calibrate robot --simulate --plant-robot` must find it.
physical:
  spring_rate: 1500.0
  payload_mass: 0.21
  payload_offset: 0.03
sliders:
  home_offsets: [-0.0005, 0.0009, -0.0003, 0.0004, -0.0008, 0.0002, -0.0006, 0.0003, 0.0007]
tools:
  camera:
    xyz: [0.0335, 0.0012, 0.0268]
    rpy_deg: [-0.7, -10.8, 0.4]
