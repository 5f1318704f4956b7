"""Arm backends behind one `ArmBackend` protocol: the PyBullet hybrid arm, its Rigid Only
variant and the planar pymunk arm; scene files and the procedural plant.

Backends are imported lazily through `sim_backend.factory.make_backend`, so importing this
package loads neither PyBullet nor pymunk.
"""

from sim_backend.protocol import ArmBackend, SceneRef, SimulatorTruth

__all__ = ["ArmBackend", "SceneRef", "SimulatorTruth"]
