"""Fuzzing the command line (hypothesis): argument lists of ``dcji-pin plan`` and
``dcji-pin model`` built from every option with good, bad and random values, and random
words. Each case ends in a success, a typed planner failure (exit 1) or one typed line
(exit 2, or argparse's usage and error line), never a traceback, and no partial folder; a
time limit bounds the plans that run."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from fuzzing import FUZZ, MODELS, TEXT, URDFS, run_cli
from hypothesis import given, settings
from hypothesis import strategies as st

NUMBERS = ["0", "-1", "1", "2", "1e-9", "1e300", "-1e300", "nan", "inf", "-inf", "pi/2",
           "-3pi/4", "1e999", "abc", "", "0x1f", "1_0", "5e-324", "100000000", "3.5"]
INTEGERS = ["0", "1", "2", "3", "-1", "40", "100", "1.5", "abc", "", "99999999999999999999",
            "100000", "1e3"]
PLAN_OPTIONS: dict[str, tuple[int, list[str]]] = {
    # option: (values it takes, value pool)
    "--goal": (3, NUMBERS), "--inverse": (1, ["dc", "mp", "damped", "DC", "x", ""]),
    "--T": (1, NUMBERS), "--harmonics": (1, INTEGERS), "--basis": (1, ["trig", "legendre",
                                                                       "fourier"]),
    "--scheme": (1, ["homotopy", "flow", "euler", "newton"]), "--gamma-dtheta": (1, NUMBERS),
    "--tol": (1, NUMBERS), "--steps": (1, INTEGERS), "--tol-continuous": (1, NUMBERS),
    "--steps-max": (1, INTEGERS), "--refine": (1, ["auto", "newton", "replan", "no"]),
    "--max-iterations": (1, INTEGERS), "--on-singular": (1, ["raise", "damp", "ignore"]),
    "--restarts": (1, INTEGERS), "--rest-perturbation": (1, NUMBERS), "--seed": (1, INTEGERS),
    "--optimize": (1, ["energy", "time", ""]), "--optimize-start": (1, ["plan", "lam0", "x"]),
    "--coarse-steps": (1, INTEGERS), "--obstacle": (4, ["circle", "polygon", "0.3", "0.2",
                                                        "0.05", "-1", "nan", "square"]),
    "--clearance-frame": (2, ["base", "wheel_1", "nowhere", "0.05", "-1", "nan"]),
    "--margin": (1, NUMBERS), "--u-max": (1, NUMBERS),
    "--memory-limit": (1, ["1", "1k", "4GiB", "100MB", "lots", "-1", "0", "inf", "1e30"]),
    "--time-limit": (1, NUMBERS), "--flag-speed": (1, NUMBERS), "--flag-grid": (1, NUMBERS),
}
FLAGS = ["--raw-basis", "--joint-limits", "--svg", "--no-plots", "--quiet"]
MODEL_NAMES = ["trident_snake_body", "trident_snake_joint", "car", "diff_drive",
               "diff_drive_unicycle", "tiago", "no_such_model", "", str(MODELS[0]),
               str(URDFS[0]), "/", "model.toml"]


@st.composite
def plan_arguments(draw) -> list[str]:
    argv = ["plan", draw(st.sampled_from(MODEL_NAMES))]
    for option in draw(st.lists(st.sampled_from(sorted(PLAN_OPTIONS)), max_size=4)):
        count, pool = PLAN_OPTIONS[option]
        n = draw(st.integers(0, count + 1)) if draw(st.booleans()) else count
        argv += [option, *draw(st.lists(st.sampled_from(pool) | TEXT, min_size=n,
                                        max_size=n))]
    argv += draw(st.lists(st.sampled_from(FLAGS), max_size=2))
    if draw(st.integers(0, 9)) == 0:
        argv.insert(draw(st.integers(1, len(argv))), draw(TEXT | st.sampled_from(
            ["--", "-", "--goal=1", "--unknown", "-pi", "--T=2"])))
    return argv


@settings(FUZZ, max_examples=300)
@given(argv=plan_arguments())
def test_plan_argument_lists(argv):
    folder = Path(tempfile.mkdtemp(prefix="dcji-fuzz-"))
    out = folder / "out"
    try:
        # last, so that they win over the drawn ones: a bounded plan into a fresh folder
        code, stdout, _ = run_cli([*argv, "--time-limit", "1", "--max-iterations", "60",
                                   "--steps-max", "800", "--no-plots", "--quiet",
                                   "--out", str(out)], codes=(0, 1, 2))
        helped = code == 0 and any(a in ("-h", "--help") for a in argv)  # usage, exit 0
        assert out.exists() == (code == 0 and not helped)
        if code == 0 and not helped:
            assert stdout.strip().split("\n")[-1] == str(out)
            assert {"results.json", "trajectory.csv"} <= {p.name for p in out.iterdir()}
        assert [p.name for p in folder.iterdir()] in ([], ["out"])  # no lock, no temporary
    finally:
        shutil.rmtree(folder, ignore_errors=True)


@settings(FUZZ, max_examples=120)
@given(argv=st.lists(TEXT | st.sampled_from(
    ["plan", "model", "view", "sweep", "paper", "--frame", "base_link", "--help", "--version",
     "--summary", "--html", *MODEL_NAMES]), min_size=1, max_size=4))
def test_random_words(argv):
    """Random words: a subcommand or not, options or not. ``--help`` and ``--version``
    exit 0; commands that would start a server or a cluster are not run."""
    if "--help" in argv or "--version" in argv:
        return
    if argv[0] == "view" and "--html" not in argv[1:-1]:
        return  # a live meshcat server
    if argv[0] == "sweep" and "--summary" not in argv:
        argv = [*argv, "--summary", tempfile.gettempdir() + "/dcji-no-such-sweep"]
    if argv[0] == "paper" or (argv[0] == "plan" and len(argv) > 1):
        return  # the paper's plans, a real plan (test_plan_argument_lists bounds those)
    run_cli(argv)
