"""Cluster-space kinematics (Sec. III.A, eqs 5-8): the 4-robot tetrahedron and the 9-robot prism."""

from .base import ClusterKinematics
from .prism import TABLE_X, TABLE_XII, Prism
from .tetrahedron import TABLE_V, Tetrahedron

__all__ = ["ClusterKinematics", "Prism", "Tetrahedron", "TABLE_V", "TABLE_X", "TABLE_XII"]
