"""One station factory for every experiment, chosen by the scenario's typed backend.

- ``simulated``: the MultibodyPlant robot, its rendered camera and the experiment's scene
  (``diagrams/stations/sim.py``), on simulated time;
- ``emulator``: the hardware station against a Teensy emulator spawned for the run (a dry run of the robot
  PC's program), on the wall clock;
- ``robot``: the hardware station against the Teensy on ``port`` and the real camera, on the wall clock.

Both kinds export the same ``robot.*`` and ``camera0.*`` ports; the simulation adds ``truth.*``, the
hardware ``hardware.*``.
"""

import dataclasses
import enum

from pydrake.geometry import Meshcat

from ckm_drake.declared import param
from ckm_drake.params import RobotParams
from ckm_drake.plant import PlantParams, simulated_robot
from diagrams.stations.session import Hardware
from systems.sim_camera import SimCameraConfig
from systems.slider_state_estimator import ESTIMATES


class Backend(enum.StrEnum):
    SIMULATED = "simulated"
    EMULATOR = "emulator"
    ROBOT = "robot"


@dataclasses.dataclass
class StationConfig:
    """Which station a scenario runs on."""

    backend: str = param("simulated", choices=("simulated", "emulator", "robot"))
    """'simulated', 'emulator' (dry run: the hardware station against a spawned Teensy emulator) or
    'robot'."""
    port: str = ""
    """The Teensy's serial port (backend 'robot'), e.g. /dev/ttyACM0."""
    camera: str = ""
    """The real camera (backends 'emulator' and 'robot'): a device index, a video file, a stream URL or
    'realsense'."""
    parked: bool = False
    """The tables stand at home (the last session left them there): zero them where they stand instead of
    homing them on their end-stop switches before the first run."""
    estimate: str = param("equilibrium", choices=ESTIMATES)
    """What the robot estimates of itself from its sliders: 'equilibrium' (the jointed model's static
    equilibrium under gravity, with the robot description's physical values) or 'constant_curvature' (the
    paper's inverse cable map: no gravity, for comparison)."""
    emulator: str = param("python", choices=("python", "firmware"))
    """Backend 'emulator': 'python' (hardware_interface/teensy_emulator.py) or 'firmware' (the firmware's
    C++ core built for the PC, firmware/host)."""

    @property
    def kind(self) -> Backend:
        return Backend(self.backend)

    @property
    def on_hardware(self) -> bool:
        return self.kind is not Backend.SIMULATED

    @property
    def link_port(self) -> str:
        """What :func:`diagrams.stations.session.hardware_session` opens."""
        return "emulator" if self.kind is Backend.EMULATOR else self.port


def make_station(
    config: StationConfig,
    robot: RobotParams,
    plant: PlantParams,
    camera: SimCameraConfig,
    *,
    control_period: float,
    hardware: Hardware | None = None,
    scene=None,
    meshcat: Meshcat | None = None,
    meshcat_publish_period: float | None = None,
    replay=None,
):
    """The station Diagram (named "station") for ``config``'s backend. The hardware backends need the
    opened ``hardware``; the simulated one adds ``scene`` (the experiment's objects) and ``camera``. With
    ``replay`` (a ``diagrams.stations.replay.Replay``), whatever the backend, a flight log's replay. The
    simulated plant is ``plant``'s physical robot (``simulated_robot``: ``robot``, the model, unless the
    scenario says otherwise)."""
    if replay is not None:
        from diagrams.stations.replay import make_replay_station

        return make_replay_station(robot, replay, config.estimate)
    if config.on_hardware:
        from diagrams.stations.hardware import make_hardware_station

        if hardware is None:
            raise ValueError(f"station.backend = {config.backend!r} needs an opened hardware session")
        diagram, _ = make_hardware_station(
            robot,
            hardware.link,
            hardware.camera,
            period=control_period,
            camera_period=1.0 / camera.fps,
            estimate=config.estimate,
        )
        return diagram
    from diagrams.stations.sim import make_sim_station

    diagram, _ = make_sim_station(
        robot,
        plant,
        camera=camera,
        scene=scene,
        meshcat=meshcat,
        meshcat_publish_period=meshcat_publish_period,
        plant_robot=simulated_robot(robot, plant),
        estimate=config.estimate,
    )
    return diagram
