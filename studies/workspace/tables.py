"""What the workspace study's parts share: the slice heights of the pose grid and the reading of its
CSV tables (`study` writes them, `summary` and `figures` read them)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

SLICE_HEIGHTS = (1.2, 1.4, 1.6)


def read_csv_rows(path: Path) -> list[dict]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def columns_of(rows: list[dict]) -> dict[str, np.ndarray]:
    """The rows as columns: numbers as float arrays ('' -> NaN), anything else as strings."""
    cols = {}
    for c in rows[0]:
        vals = [r[c] for r in rows]
        try:
            cols[c] = np.array([float(v) if v != "" else math.nan for v in vals])
        except ValueError:
            cols[c] = np.array(vals)
    return cols
