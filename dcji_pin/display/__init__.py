"""Pictures of plans: matplotlib figures, the ground-plane sketch of a robot, and the meshcat
viewer."""
