"""The PyBullet hybrid arm (and its Rigid Only variant), headless."""

from sim_backend.pybullet.backend import PyBulletArm
from sim_backend.pybullet.truth import PyBulletTruth

__all__ = ["PyBulletArm", "PyBulletTruth"]
