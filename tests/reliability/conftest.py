"""The reliability tests reuse the node tests' harness (probe node, params files, diagnostics)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "nodes"))
