"""The perception, planning and control workers and the arm node, each its own package,
talking over zenoh. Built by the perception, planning, control and service issues."""
