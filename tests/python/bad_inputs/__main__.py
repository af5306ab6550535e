"""``python tests/python/bad_inputs [--defects] [--classes CLASS ...]``: the census table."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bad_inputs.census import main  # (after the path to tests/python)

sys.exit(main(sys.argv[1:]))
