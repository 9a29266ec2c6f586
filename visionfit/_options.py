"""Option types shared by the command lines (the CLI, the studio's and the folder runs' commands)."""

from __future__ import annotations

import argparse


def whole_number(least: int):
    """An argparse type: a whole number of at least ``least``.

    Examples
    --------
    >>> whole_number(1)("3")
    3
    """
    wanted = "a positive whole number" if least == 1 else f"a whole number of at least {least}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {wanted}, got {text!r}") from None
        if value < least:
            raise argparse.ArgumentTypeError(f"expected {wanted}, got {text!r}")
        return value
    return parse
