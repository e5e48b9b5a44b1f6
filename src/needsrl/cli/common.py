"""Argument types shared by the command line's modules."""

from __future__ import annotations

import argparse


def _integer_at_least(text: str, low: int) -> int:
    try:
        value = int(text)
    except ValueError:
        value = low - 1
    if value < low:
        raise argparse.ArgumentTypeError(f"got {text!r}; allowed: an integer >= {low}")
    return value


def positive(text: str) -> int:
    """An argparse type: an integer >= 1."""
    return _integer_at_least(text, 1)


def non_negative(text: str) -> int:
    """An argparse type: an integer >= 0."""
    return _integer_at_least(text, 0)
