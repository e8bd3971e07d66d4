"""Planning: the problem, the planner options, the Jacobian inverses, the continuation
schemes, the certification of the end point, the state constraints, the optimisation, the
pipeline of stages after the plain plan, and :func:`~dcji_pin.planning.planner.plan`."""
