"""Argument types of the ``robocal`` command line: whole and real numbers checked by argparse.

Each raises ``argparse.ArgumentTypeError`` (argparse prints it as one usage line, exit status 2).
"""

from __future__ import annotations

import argparse
import math


def positive_int(value: str) -> int:
    """A whole number >= 1."""
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"takes a whole number >= 1, got {value!r}")
    return n


def real_number(accept, message: str):
    """An argument type: a finite number for which ``accept(x)`` holds, else
    ``message.format(value=repr(value))`` (e.g. ``"--dwell takes seconds in [0, 3600], got
    {value}"``)."""

    def parse(value: str) -> float:
        try:
            x = float(value)
        except ValueError:
            x = math.nan
        if not (math.isfinite(x) and accept(x)):
            raise argparse.ArgumentTypeError(message.format(value=repr(value)))
        return x

    return parse


positive_float = real_number(lambda x: x > 0, "takes a number > 0, got {value}")
"""A finite number > 0."""


def jobs(value: str) -> int:
    """The ``-j/--jobs`` count: a whole number >= 1."""
    try:
        return positive_int(value)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"--jobs takes a whole number >= 1, got {value!r}") from None
