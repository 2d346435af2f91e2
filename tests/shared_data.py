"""Where the project's shared material is: ``../shared`` beside the repository (as CI lays
it out), or ``VM_SHARED_DIR``."""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("VM_SHARED_DIR") or REPO.parent / "shared")
CHESSBOARD_DIR = SHARED / "data" / "opencv_chessboard"
