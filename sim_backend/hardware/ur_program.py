"""The HyReach URScript program and its RTDE register map.

The `ur-rtde` driver does not upload code: the program below is installed once on the
controller (saved in a program node or sent to port 30002 by the lab) and runs while HyReach
drives the arm. It reads the command from RTDE input registers and reports back on output
registers, so the host needs only the RTDE port (30004). It has been written against UR's
URScript manual and exercised only through the controller emulator, which implements the same
register semantics; run it on URSim before a real arm (docs/HARDWARE.md).
"""

from __future__ import annotations

# input registers (host -> controller)
IN_SEQ = "input_int_register_0"  # command sequence number, incremented per command
IN_CMD = "input_int_register_1"  # CMD_MOVEJ or CMD_STOP
IN_HOST_HB = "input_int_register_2"  # host heartbeat, changes at least every 0.1 s
IN_Q = tuple(f"input_double_register_{i}" for i in range(6))  # joint target, rad
IN_SPEED = "input_double_register_6"  # rad/s
IN_ACCEL = "input_double_register_7"  # rad/s^2
INPUTS = (IN_SEQ, IN_CMD, IN_HOST_HB, *IN_Q, IN_SPEED, IN_ACCEL)

# output registers and state (controller -> host)
OUT_ACK = "output_int_register_0"  # last command sequence number executed
OUT_PROGRAM_HB = "output_int_register_1"  # the program's own heartbeat, +1 per cycle
OUTPUTS = (
    "timestamp",
    "actual_q",
    "actual_qd",
    "robot_mode",
    "safety_mode",
    "runtime_state",
    OUT_ACK,
    OUT_PROGRAM_HB,
)

CMD_NONE, CMD_MOVEJ, CMD_STOP = 0, 1, 2
HOST_TIMEOUT_S = 0.5  # the program stops the arm when the host heartbeat is older than this
RUNTIME_PLAYING = 2

URSCRIPT = """\
def hyreach_rtde():
  # HyReach register protocol, see sim_backend/hardware/ur_program.py
  global target = get_actual_joint_positions()
  global speed = 0.1
  global accel = 0.5
  global moving = False
  thread mover():
    movej(target, a=accel, v=speed)
    moving = False
  end
  mover_thread = 0
  done_seq = read_input_integer_register(0)
  host_hb = read_input_integer_register(2)
  host_age = 0
  beat = 0
  write_output_integer_register(0, done_seq)
  while True:
    seq = read_input_integer_register(0)
    if seq != done_seq:
      cmd = read_input_integer_register(1)
      if moving:
        kill mover_thread
        moving = False
      end
      if cmd == 1:
        q0 = read_input_float_register(0)
        q1 = read_input_float_register(1)
        q2 = read_input_float_register(2)
        q3 = read_input_float_register(3)
        q4 = read_input_float_register(4)
        q5 = read_input_float_register(5)
        target = [q0, q1, q2, q3, q4, q5]
        speed = read_input_float_register(6)
        accel = read_input_float_register(7)
        moving = True
        mover_thread = run mover()
      else:
        stopj(4.0)
      end
      done_seq = seq
      write_output_integer_register(0, done_seq)
    end
    hb = read_input_integer_register(2)
    if hb != host_hb:
      host_hb = hb
      host_age = 0
    else:
      host_age = host_age + get_steptime()
    end
    if moving and host_age > 0.5:
      kill mover_thread
      moving = False
      stopj(4.0)
      textmsg("hyreach: host heartbeat lost, arm stopped")
    end
    beat = beat + 1
    write_output_integer_register(1, beat)
    sync()
  end
end
hyreach_rtde()
"""
