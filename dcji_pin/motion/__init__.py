"""Motions of a system: the control bases u(t) = P(t)λ, the RK4 stage tape, the rollout
(K(λ), J(λ)), the accurate continuous integration, trajectories, running costs and path
metrics."""
