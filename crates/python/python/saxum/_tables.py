"""CSV tables of run and study folders as pandas DataFrames, or dicts of numpy arrays.

Every number Saxum writes to a CSV file is the shortest text that reads back to the same
float64 (Rust's `{:e}` / `{}`), so both routes give the exact values: pandas with
``float_precision="round_trip"``, the fallback with Python's ``float``.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Dict, Union

import numpy as np

try:  # pandas is optional: tables become dicts of numpy arrays without it
    import pandas as pd
except ImportError:  # pragma: no cover - exercised by monkeypatching `pd` in the tests
    pd = None

Table = Union["pd.DataFrame", Dict[str, np.ndarray]]


def _exact_option() -> dict:
    """The `read_csv` option for exact floats: ``float_precision="round_trip"`` before pandas
    3.1, whose one converter is exact (and which deprecates the option)."""
    if pd is None:
        return {}
    major, minor = (int(x) for x in pd.__version__.split(".")[:2])
    return {} if (major, minor) >= (3, 1) else {"float_precision": "round_trip"}


_EXACT = _exact_option()


def _column(values):
    """A numpy array of one CSV column: int64 where every value is an integer, float64 where
    every value is a number (`NaN`, `inf` included), else the strings."""
    try:
        return np.array([int(v) for v in values], dtype=np.int64)
    except ValueError:
        pass
    try:
        return np.array([float(v) for v in values], dtype=np.float64)
    except ValueError:
        return np.array(values, dtype=object)


def parse_csv(text: str, source: str = "<text>") -> Table:
    """Parses CSV text with a header line (``source`` names it in errors)."""
    if pd is not None:
        return pd.read_csv(io.StringIO(text), **_EXACT)
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise ValueError(f"{source}: empty file (no header line)")
    header, body = rows[0], rows[1:]
    for k, r in enumerate(body):
        if len(r) != len(header):
            raise ValueError(
                f"{source}:{k + 2}: {len(r)} fields, the header has {len(header)}"
            )
    return {name: _column([r[j] for r in body]) for j, name in enumerate(header)}


def read_csv(path: Union[str, Path]) -> Table:
    """Reads a CSV file of a run or study folder."""
    path = Path(path)
    return parse_csv(path.read_text(encoding="utf-8"), str(path))


def frame_of(columns: Dict[str, list], index=None) -> Table:
    """A table from columns (lists), as a DataFrame where pandas is present."""
    if pd is not None:
        return pd.DataFrame(columns, index=index)
    return {k: np.asarray(v) for k, v in columns.items()}
