"""an_envs: multi-UAV adaptive navigation in 3D scalar fields (Lee, Kitts, Neumann, McDonald).

The core (this package minus ``envs/``) is pure NumPy: the AR.Drone vehicle model (eq 2), Von
Karman wind (eq 3), sensor noise, the scalar fields of App. D, the 4- and 9-robot cluster-space
kinematics (Apps. B, C) and the resolved-rate controller (eq 8), composed by :class:`ClusterSim`.
"""

from . import fields
from .cluster import Prism, Tetrahedron
from .controller import ControllerConfig
from .dynamics import VehicleParams
from .fields import paper_field
from .gradient import estimate_gradient
from .sensors import SensorConfig
from .sim import ClusterSetpoint, ClusterSim
from .wind import WindConfig

__version__ = "0.1.0"

# The fronts (Gymnasium) live in an_envs.envs; importing the package registers their ids.
from .envs import register_envs as _register_envs  # noqa: E402

_register_envs()

__all__ = [
    "ClusterSetpoint",
    "ClusterSim",
    "ControllerConfig",
    "Prism",
    "SensorConfig",
    "Tetrahedron",
    "VehicleParams",
    "WindConfig",
    "estimate_gradient",
    "fields",
    "paper_field",
]
