"""The docs' dynamics figure: τ(t) of a rest-to-rest plan, and its simulation beside the plan.

    python scripts/dynamics_figures.py [--out docs/images]

Plans the paper's problem with joint inputs (``models/trident_snake_joint.toml``) at rest at
both ends (``rest = "both"``), then drives the full constrained dynamics with the plan's
torques, open loop (:func:`dcji_pin.motion.simulate.simulate_result`), and writes
``dynamics_torques.png`` (τ_i(t) of the three joint motors) and ``dynamics_simulated.png``
(the planned and the simulated XY path of the body). It prints the numbers the docs quote.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import dcji_pin
from dcji_pin.display.plots_dynamics import plot_simulated_path, plot_torques
from dcji_pin.motion.simulate import simulate_result
from dcji_pin.planning.planner import Problem, plan

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "docs" / "images"))
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    system = dcji_pin.load("trident_snake_joint")
    result = plan(Problem.from_system(system, rest="both"))
    units = [a["unit"] for a in result.dynamics["actuators"]]
    plot_torques(result.trajectory, out / "dynamics_torques", formats=("png",), units=units)
    sim = simulate_result(result)
    names = list(system.robot.coordinate_names)
    ix, iy = names.index("x"), names.index("y")
    plot_simulated_path(sim.c_plan[:, [ix, iy]], sim.c_sim[:, [ix, iy]],
                        out / "dynamics_simulated", formats=("png",))
    u = result.trajectory.u
    print(f"success {result.success}, continuous error {result.continuous_error:.3e}")
    print(f"|u(0)| = {np.abs(u[0]).max():.1e}, |u(T)| = {np.abs(u[-1]).max():.1e}")
    for a in result.dynamics["actuators"]:
        print(f"{a['name']}: peak {a['peak']:.4g} {a['unit']} at t = {a['peak_t']:.3g} s, "
              f"rms {a['rms']:.4g}")
    print(f"energy drawn {result.dynamics['energy_drawn']:.4g} J, "
          f"peak power {result.dynamics['power_peak']:.4g} W")
    print(f"simulation: deviation {sim.deviation:.2e}, end point {sim.end_error:.2e}, "
          f"constraint residual {sim.constraint_residual:.2e} m/s, {sim.evaluations} "
          f"evaluations")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
