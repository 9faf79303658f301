"""The validator's defect messages: the codes and the ``"code: what (k of n nouns:
i, j, ...)"`` form every check of :mod:`ndtree.check` reports in."""
from __future__ import annotations

import numpy as np

#: At most this many offending indices are listed in a defect message.
MAX_REPORTED = 5

DEFECT_CODES = (
    # 1. structure
    "shape", "non-finite", "index-range", "repeated-vertex",
    # 2. orientation
    "degenerate", "inverted",
    # 3. vertices
    "duplicate-vertex", "unused-steiner",
    # 4. input points
    "missing-input", "moved-input",
    # 5. facets
    "duplicate-simplex", "facet-multiplicity", "facet-same-side",
    # 6. boundary
    "vertex-outside", "boundary-off-domain", "boundary-inward",
    # 7. measures
    "volume", "boundary-measure",
    # 8. tree
    "tree-shape", "tree-range", "tree-duplicate-leaf", "tree-overlap", "tree-cover", "balance",
    # 9. claims: derived arrays, the construction's invariants
    "edge-set", "edge-length", "total-edge-length", "simplex-outside-leaf", "triangle-outside-square",
    "angle-bound",
)


def _fmt(idx, limit=MAX_REPORTED) -> str:
    idx = np.asarray(idx).ravel()
    text = ", ".join(str(int(i)) for i in idx[:limit])
    return text + (", ..." if idx.size > limit else "")


def _defect(out, code, what, idx=None, noun=None, total=None):
    """Append ``"code: what (k of total nouns: i, j, ...)"``."""
    assert code in DEFECT_CODES, code
    msg = f"{code}: {what}"
    if idx is not None:
        idx = np.asarray(idx).ravel()
        count = f"{idx.size} of {total}" if total is not None else f"{idx.size}"
        msg += f" ({count} {noun}: {_fmt(idx)})"
    out.append(msg)
