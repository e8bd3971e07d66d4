"""The robot: its model from a URDF and a model file, the wheel constraints (Pfaffian rows
A(q) v = 0), the outputs k(q), the joint limits, and the driftless control system q̇ = G(q)u
(:class:`~dcji_pin.robot.system.System`) they make."""
