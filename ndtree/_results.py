"""Result files of the experiments (Theorem 10, compare3d, planar): JSON and CSV."""
from __future__ import annotations

import csv
import json
import math

import numpy as np


def jsonable(v):
    """``v`` with numpy scalars and arrays as plain Python values; non-finite floats as None
    (JSON has no NaN)."""
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return jsonable(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if math.isfinite(v) else None
    return v


def write_json(result, path):
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(jsonable(result), fh, indent=1, allow_nan=False)
        fh.write("\n")


def write_csv(path, columns, rows):
    """Rows (dicts) under ``columns``; missing or None values as empty cells."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r[k]) for k in columns})
