"""Studies built on the planner: the paper's reproduction, the closed-form reference of the
trident snake, and sweeps over many problems."""
