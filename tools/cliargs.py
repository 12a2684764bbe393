"""Argument types shared by the command-line tools and benchmarks (``type=`` of argparse).

Each one turns a bad value into argparse's one-line usage error naming the option and the
value (never a traceback from deep inside a run that divides by a zero duration).
"""

from __future__ import annotations

import argparse
import math


def finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def integer(text: str) -> int:
    try:
        return int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def _bounded(parse, ok, rule: str, name: str):
    """``parse``, then refuse a value for which ``ok(value)`` is false: "must be <rule>"."""
    def check(text: str):
        v = parse(text)
        if not ok(v):
            raise argparse.ArgumentTypeError(f"{text!r}: must be {rule}")
        return v
    check.__name__ = check.__qualname__ = name
    return check


positive_float = _bounded(finite_float, lambda v: v > 0, "> 0", "positive_float")
nonnegative_float = _bounded(finite_float, lambda v: v >= 0, ">= 0", "nonnegative_float")
positive_int = _bounded(integer, lambda v: v >= 1, ">= 1", "positive_int")
nonnegative_int = _bounded(integer, lambda v: v >= 0, ">= 0", "nonnegative_int")
