"""Robot-side bindings for the scoop-toss controller.

`messages` holds the message layouts and the contract's numbers (generated
from the Rust types; plain ctypes, no iceoryx2 needed); `RobotSide` opens
the robot's end of the link with the settings the controller uses and
implements the handshake (it needs the iceoryx2 package, imported on first
use).
"""

from . import messages

__all__ = ["messages", "RobotSide"]


def __getattr__(name):
    if name == "RobotSide":
        from .robot_side import RobotSide

        return RobotSide
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
