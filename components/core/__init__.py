"""Shared pieces of every block: the block contract, integrators, Lie-group helpers."""
from .block import Block, BlockError, ParameterError, Port, param, param_specs

__all__ = ["Block", "BlockError", "ParameterError", "Port", "param", "param_specs"]
