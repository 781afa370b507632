"""``python -m worker.cli``: the ``hne`` command (how the system starts its own processes)."""

import sys

from worker.cli import main

sys.exit(main())
