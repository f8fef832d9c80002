"""python3 -B scripts/bswlaunch COMMAND ...: see bswlaunch/__init__.py."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))   # scripts/, where the package is

import bswlaunch  # noqa: E402

sys.exit(bswlaunch.main())
