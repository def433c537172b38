"""Serial robots: a chain of joints as a URDF describes it (:mod:`.chain`) and the robot as a
mechanism placing a marker in its base frame (:mod:`.robot`), through the seam like any other
(issue 24 builds the URDF reader, the device-file kind and the campaigns of a robot on it)."""

from .chain import Chain, Joint, chain_from_table
from .robot import SerialRobot

__all__ = ["Chain", "Joint", "SerialRobot", "chain_from_table"]
