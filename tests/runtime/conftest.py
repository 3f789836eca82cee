"""Runtime tests build machines by hand (``handmade.py``) so they do not depend on the parser."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
