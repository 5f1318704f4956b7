# HyReach hardware rig (see docs/HARDWARE.md). Serve it with:
#   hyreach worker arm --backend hardware --config configs/hardware.example.yaml
# Relative camera paths are taken relative to this file.
type: hardware

# The arm description (DH, soft segment, camera size) defaults to the UR5e + B3 of
# hyreach.arm_description; override fields here, e.g. the measured soft-segment coefficients.
arm:
  soft:
    pressure_max: 100.0            # kPa, must not exceed the regulators' own limit
  camera:
    width: 320                     # must match the calibration file
    height: 240

rigid:
  type: ur-rtde                    # RTDE + the HyReach URScript program (ur-rtde-lib: ur_rtde)
  host: 192.168.1.10
  port: 30004
  frequency_hz: 125

pressure:
  type: serial-regulator
  port: /dev/serial/by-id/usb-HyReach_REG3-if00   # stable name; /dev/ttyUSB0 works too
  baudrate: 115200
  heartbeat_period_s: 0.05
  device_timeout_s: 0.5            # the controller vents on its own after this without us

tracker:
  type: serial-tracker
  port: /dev/serial/by-id/usb-EM_Tracker-if00
  baudrate: 115200
  T_world_tracker:                 # field generator in the world (from the base calibration)
    xyz: [0.60, -0.40, 0.0]
    quat_xyzw: [0.0, 0.0, 0.3826834, 0.9238795]
  T_sensor_tip:                    # sensor-to-tip calibration (pivot calibration, HARDWARE.md)
    xyz: [0.0, 0.0, 0.012]
    quat_xyzw: [0.0, 0.0, 0.7071068, 0.7071068]

camera:
  type: opencv
  source: 0                        # /dev/video0; a file, URL or image pattern also works
  calibration: tip_camera.example.yaml
  undistort: true
  T_tip_cam:
    xyz: [0.0, 0.0, 0.005]
    quat_xyzw: [0.0, 0.0, 0.0, 1.0]

safety:
  pressures_enabled: false         # bring-up step 1: dry run, every pressure clipped to 0
  pressure_max_kpa: 60.0           # below soft.pressure_max until the segment is proven
  joint_speed: 0.25                # rad/s; bring-up step 2: raise slowly
  joint_accel: 0.5                 # rad/s^2
  max_joint_step: 0.3              # rad per command
  pose_timeout_s: 0.25
  state_timeout_s: 0.25
  heartbeat_timeout_s: 0.5
