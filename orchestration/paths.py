"""Where the project is on disk: the one definition every package reads (it sits with
``errors.py`` at the bottom of the house, so any module can import it without climbing)."""
from __future__ import annotations

from pathlib import Path

#: The checkout's root (the folder holding ``orchestration/``, ``components/``, ``scenarios/``).
PROJECT = Path(__file__).resolve().parent.parent
#: Where ``make fmus`` puts the built FMUs and where scenarios look for them by default.
FMU_DIR = PROJECT / "fmus"
