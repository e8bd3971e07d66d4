"""The CLI's option flags: the groups' methods reach the options, the options check the
values (one line naming the field, exit 2)."""

from __future__ import annotations

import argparse

import pytest

from dcji_pin.cli import EXIT_USER_ERROR, main
from dcji_pin.cli.plan import _options, register
from dcji_pin.planning.optimize import OptimizeOptions
from dcji_pin.planning.state_constraints import EnforceOptions


def _parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    return parser.parse_args(["plan", "trident_snake_body", *argv])


def test_method_flags_reach_the_groups():
    options = _options(_parse("--optimize", "energy", "--optimize-method", "sqp-feasible",
                              "--constraint-method", "nullspace", "--steps", "80"))
    assert options.minimize == OptimizeOptions(method="sqp-feasible")
    assert options.enforce == EnforceOptions(method="nullspace")
    assert (options.optimize, options.steps) == ("energy", 80)


def test_no_flags_are_the_defaults():
    options = _options(_parse())
    assert options.minimize == OptimizeOptions() and options.enforce == EnforceOptions()
    assert (options.tol, options.steps_max) == (1e-9, 6400)
    assert _options(_parse("--steps", "8000")).steps_max == 8000


@pytest.mark.parametrize("argv, field", [
    (["--optimize-method", "newton"], "minimize.method"),
    (["--constraint-method", "x"], "enforce.method"),
    (["--tol", "-1"], "tol"), (["--steps", "0"], "steps"), (["--seed", "-2"], "seed"),
    (["--restarts", "-1"], "restarts"), (["--time-limit", "0"], "time_limit"),
    (["--flag-grid", "-3"], "flag_grid"), (["--rest-perturbation", "nan"], "rest_perturbation"),
    (["--steps-max", "10"], "steps_max"), (["--refine", "x"], "refine"),
    (["--scheme", "x"], "scheme"), (["--inverse", "x"], "inverse"),
])
def test_bad_values_are_named_by_the_options(argv, field, tmp_path, capsys):
    code = main(["plan", "trident_snake_body", *argv, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == EXIT_USER_ERROR
    assert err.startswith("dcji-pin: error: ") and len(err.splitlines()) == 1
    assert field in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()
