"""The ``dcji-pin`` command line: one module per subcommand, each with ``register``.

Every user error (a :class:`~dcji_pin.errors.DcjiError`, or an OSError on a path the user
gave: a name too long, a folder without permission) ends as one line on stderr and a
non-zero exit, never a traceback; Ctrl-C ends with a message and exit code 130.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..errors import DcjiError

__all__ = ["main", "one_line"]

COMMANDS = ("paper", "plan", "model", "view", "sweep", "simulate")
EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="dcji-pin",
        description="Motion planning of non-holonomic robots with Jacobian inverses "
                    "(dynamically consistent or Moore-Penrose) in the endogenous "
                    "configuration space, on Pinocchio.",
    )
    from .._version import __version__

    parser.add_argument("--version", action="version", version=f"dcji-pin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f".{name}", __name__).register(sub)
    return parser


def one_line(text: object) -> str:
    """``str(text)`` with its line breaks and other control characters escaped (``\\n``,
    ``\\x1e``): a message that quotes a user's key or value stays one line."""
    return "".join(c if c.isprintable() or c == " " else repr(c)[1:-1]
                   for c in str(text))


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``dcji-pin`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except DcjiError as exc:
        print(f"dcji-pin: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("dcji-pin: interrupted; no result written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:  # a path the user gave that the system refuses (too long, denied)
        where = f"{exc.filename}: " if exc.filename is not None else ""
        print(f"dcji-pin: error: {one_line(where + (exc.strerror or str(exc)))}",
              file=sys.stderr)
        return EXIT_USER_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
