"""The value types of the command line's arguments (argparse ``type=`` functions): each turns
one argument's text into its value, or raises argparse.ArgumentTypeError naming the text and
what was expected, which the parser prints as one line (pi2kcca.cli)."""

from __future__ import annotations

import argparse
import math

from pi2kcca.plan import MAX_ITERATIONS


def floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got '{text}'")
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got '{text}'")
    return values


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got '{text}'")
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {value}")
    return value


def n_basis(text: str) -> int:
    """An argparse type: basis functions M, in [2, 1000] as task files allow."""
    value = positive_int(text)
    if not 2 <= value <= 1000:
        raise argparse.ArgumentTypeError(f"expected 2 to 1000 basis functions (as task files "
                                         f"allow), got {value}")
    return value


def folder(text: str) -> str:
    """An argparse type: an output folder; '' would be the current directory."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a folder name, got '{text}'")
    return text


def at_most_a_million(what: str):
    """An argparse type: a whole number in [1, MAX_ITERATIONS] of `what` (iterations,
    repeats)."""

    def parse(text: str) -> int:
        value = positive_int(text)
        if value > MAX_ITERATIONS:
            raise argparse.ArgumentTypeError(
                f"expected at most {MAX_ITERATIONS:,} {what} (as task files allow), got {value}")
        return value

    return parse


iterations, repeats = at_most_a_million("iterations"), at_most_a_million("repeats")


def seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got '{text}'")
    if not 0 <= value < 2**64:
        raise argparse.ArgumentTypeError(f"expected a seed in [0, 2^64), got {value}")
    return value


def float_or_none(text: str) -> float | None:
    if text.lower() in ("none", "auto"):
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number or 'none', got '{text}'")


def integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got '{text}'")


def number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got '{text}'")


def seconds(text: str) -> float:
    value = number(text)
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number of seconds >= 0, got "
                                         f"'{text}'")
    return value


def fps(text: str) -> float:
    from pi2kcca.animation import FPS_RANGE, MAX_FPS, MIN_FPS

    value = number(text)
    if not (MIN_FPS <= value <= MAX_FPS):
        raise argparse.ArgumentTypeError(f"expected frames per second in {FPS_RANGE}, "
                                         f"got '{text}'")
    return value
