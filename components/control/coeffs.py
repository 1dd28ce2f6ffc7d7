"""Coefficient lists and matrices given as text (an FMU's String parameter) or as numbers.

An FMU's parameter vectors have a size fixed when it is built, so a transfer function's
numerator and denominator, whose lengths are the user's choice, are String parameters:
``"1, 2"`` (commas or spaces between the numbers) and, for a matrix, rows separated by ``;``
(``"0, 1; -2, -3"``). In Python the same parameters may be given as sequences of numbers.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from components.core.block import ParameterError


def _numbers(name: str, text: str) -> list[float]:
    out = []
    for item in text.replace(",", " ").split():
        try:
            x = float(item)
        except ValueError:
            raise ParameterError(f"{name}: expected numbers separated by commas or spaces, got {item!r} in {text!r}") from None
        if not math.isfinite(x):
            raise ParameterError(f"{name}: expected finite numbers, got {item!r} in {text!r}")
        out.append(x)
    return out


def vector(name: str, value: Any, *, allow_empty: bool = False) -> np.ndarray:
    """``value`` ("1, 2", "1 2", or a sequence of numbers) as a 1-D float array."""
    if isinstance(value, str):
        if ";" in value:
            raise ParameterError(f"{name}: expected one row of numbers, got rows separated by ';' in {value!r}")
        arr = np.array(_numbers(name, value), dtype=float)
    else:
        try:
            arr = np.asarray(value, dtype=float).ravel()
        except (TypeError, ValueError):
            raise ParameterError(f"{name}: expected numbers, got {value!r}") from None
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{name}: expected finite numbers, got {value!r}")
    if arr.size == 0 and not allow_empty:
        raise ParameterError(f"{name}: expected at least one number, got {value!r}")
    return arr


def matrix(name: str, value: Any, rows: int | None = None, cols: int | None = None) -> np.ndarray:
    """``value`` ("a, b; c, d" or nested sequences) as a 2-D float array, of ``rows`` x ``cols``
    where those are given. "" is a matrix with no elements (a system without states)."""
    if isinstance(value, str):
        text = value.strip()
        parts = [] if not text else text.split(";")
        lines = [_numbers(name, part) for part in parts]
        widths = {len(line) for line in lines}
        if len(widths) > 1:
            raise ParameterError(f"{name}: expected rows of equal length, got lengths {[len(r) for r in lines]} in {value!r}")
        arr = np.array(lines, dtype=float).reshape(len(lines), widths.pop() if widths else 0)
    else:
        try:
            arr = np.atleast_2d(np.asarray(value, dtype=float))
        except (TypeError, ValueError):
            raise ParameterError(f"{name}: expected a matrix of numbers, got {value!r}") from None
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{name}: expected finite numbers, got {value!r}")
    if arr.size == 0:
        arr = np.zeros((rows or 0, cols or 0))
    if (rows is not None and arr.shape[0] != rows) or (cols is not None and arr.shape[1] != cols):
        want = f"{rows if rows is not None else 'n'} x {cols if cols is not None else 'n'}"
        raise ParameterError(f"{name}: expected a {want} matrix, got {arr.shape[0]} x {arr.shape[1]} from {value!r}")
    return arr
