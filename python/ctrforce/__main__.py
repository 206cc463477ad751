"""``python -m ctrforce calibrate|sweep ...`` (what ``ctrforce calibrate|sweep`` runs)."""

import sys

from .cli import main

sys.exit(main())
