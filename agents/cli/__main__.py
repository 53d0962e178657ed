"""``python -m agents.cli ARGS`` runs ``predef ARGS``."""

import sys

from agents.cli import main

sys.exit(main())
