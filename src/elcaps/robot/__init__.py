"""A URDF robot: its model, its shipped files, its SRDF, its kinematics and its structural pair rules.

``from elcaps.robot import load_robot`` keeps working: :class:`Robot`, :func:`load_robot` and
:data:`KNOWN_ROBOTS` are re-exported here from :mod:`.model` and :mod:`.files`.
"""

from .files import KNOWN_ROBOTS
from .model import Robot, load_robot

__all__ = ["KNOWN_ROBOTS", "Robot", "load_robot"]
