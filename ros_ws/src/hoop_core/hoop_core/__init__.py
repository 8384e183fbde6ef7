"""hoop_core: the ROS-free core of the robotic hula-hoop.

Model (`HoopPoleModel`, `Params`), controllers, estimators and integration; usable and
testable without ROS.
"""

from hoop_core.model import ContactWrench, HoopPoleModel
from hoop_core.params import POLE_DOFS, Params

__all__ = ["POLE_DOFS", "ContactWrench", "HoopPoleModel", "Params"]
