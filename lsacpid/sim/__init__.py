"""PyBullet simulation: world (ground, physics clock), robot (URDF, v/omega -> wheels), camera
(geometry + ground renderer), and the ``Simulation`` facade the environment composes."""

from lsacpid.sim.camera import CameraConfig
from lsacpid.sim.robot import RobotConfig
from lsacpid.sim.simulation import Simulation
from lsacpid.sim.world import SimConfig

__all__ = ["CameraConfig", "RobotConfig", "SimConfig", "Simulation"]
