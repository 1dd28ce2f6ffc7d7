"""Environment blocks for the horizontal plane: current, wind, waves (all seeded, deterministic).

``BLOCKS`` maps each block's registry name (its FMU file stem) to "module:Class".
"""
BLOCKS: dict[str, str] = {
    "current": "components.environment.current:Current",
    "wind": "components.environment.wind:Wind",
    "waves": "components.environment.waves:Waves",
}
