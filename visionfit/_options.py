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


def output_path(text: str) -> str:
    """An argparse type: the name of a file or folder to write; an empty one (an unset shell
    variable, ``-o "$OUT"``) is refused rather than taken for the current folder.

    Examples
    --------
    >>> output_path("out.png")
    'out.png'
    """
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected the name of a file or folder to write, got {text!r}")
    return text
