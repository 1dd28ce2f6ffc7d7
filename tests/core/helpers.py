"""Small helpers for writing scenario files in tests."""
from __future__ import annotations

from pathlib import Path


def write(tmp_path: Path, text: str, name: str = "scen.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


LAG_STEP = """
[simulation]
start = {start}
stop = {stop}
step = {step}

[components.src]
fmu = "step"
[components.src.parameters]
t_step = 0.0
y0 = 0.0
y1 = 1.0

[components.plant]
fmu = "lag"
{multiple}
[components.plant.parameters]
T = 0.5
K = 2.0

[[connections]]
from = "src.y"
to = "plant.u"
"""
