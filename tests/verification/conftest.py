"""Shared helpers of the verification tests live next to them (references.py, rigid_states.py)."""

import pathlib
import sys

HERE = str(pathlib.Path(__file__).resolve().parent)
if HERE not in sys.path:
    sys.path.insert(0, HERE)
