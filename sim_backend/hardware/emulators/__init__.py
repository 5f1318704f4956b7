"""Protocol-level emulators of the rig's devices: a UR controller on a loopback RTDE socket, a
pressure controller and an EM tracker on pseudo-terminals, a camera as an image sequence, all
driven by one plant (`RigPlant`). Run `python -m sim_backend.hardware.emulators` for a rig in
its own process."""

from sim_backend.hardware.emulators.plant import RigPlant
from sim_backend.hardware.emulators.regulator import RegulatorEmulator
from sim_backend.hardware.emulators.rig import EmulatedRig
from sim_backend.hardware.emulators.tracker import TrackerEmulator
from sim_backend.hardware.emulators.ur_controller import URControllerEmulator

__all__ = [
    "EmulatedRig",
    "RegulatorEmulator",
    "RigPlant",
    "TrackerEmulator",
    "URControllerEmulator",
]
