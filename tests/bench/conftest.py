"""bench/ is a folder of scripts, not a package: its modules import each other by their bare
names (``from _markdown import ...``), as ``python bench/study.py`` sees them."""

import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench"
if str(BENCH) not in sys.path:
    sys.path.insert(0, str(BENCH))
