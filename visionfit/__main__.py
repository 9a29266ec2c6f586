"""``python -m visionfit``: the command line, with Ctrl-C caught before the heavy imports."""

import sys

from .cli import main

sys.exit(main())
