"""Blocks of the mpc package (FMI-free maths).

``BLOCKS`` maps each block's registry name (also its FMU file stem, unique across the
project) to "module:Class". The registry in components/registry.py merges every package's map.
"""
BLOCKS: dict[str, str] = {}
