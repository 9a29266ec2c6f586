"""The command line: ``visionfit fit | detect | compare | demo | experiments``.

:mod:`.parser` builds the argument parser and turns errors into one line on
stderr and an exit status; :mod:`.commands` carries out each sub-command with the
library's functions.

Rooms it may import: geometry, io, fitting, detection, cross_check, drawing, experiments.
"""

from .parser import build_parser, main

__all__ = ["build_parser", "main"]
