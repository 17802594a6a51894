"""Robot-side bindings for the scoop-toss controller.

`messages` holds the message layouts and the contract's numbers (generated
from the Rust types); `RobotSide` opens the robot's end of the link with
the settings the controller uses and implements the handshake.
"""

from . import messages
from .robot_side import RobotSide

__all__ = ["messages", "RobotSide"]
