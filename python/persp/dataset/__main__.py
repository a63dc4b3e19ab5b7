"""``python -m persp.dataset ...``: the same as ``persp dataset ...``."""

import sys

from .cli import main

sys.exit(main())
