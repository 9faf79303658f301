"""The output of ``python -m ndtree compare3d``: the input line and the table
printed, and the bar charts of ``compare3d.png`` (one panel per figure of merit:
tetrahedra, length / MST, dihedral angles, covered volume, time)."""
from __future__ import annotations

import numpy as np

__all__ = ["header_line", "format_table", "plot_results"]


def header_line(inp) -> str:
    """The one-line description of the input printed above the table.

    Parameters
    ----------
    inp : dict
        The ``input`` entry of :func:`~ndtree.experiment.compare3d.run_compare`'s
        result.

    Returns
    -------
    str
        Name, point and face counts, MST length, hull and surface volumes.
    """
    parts = [f"{inp['name']}: {inp['points']} points"]
    if inp.get("faces"):
        parts.append(f"{inp['faces']} faces")
    parts.append(f"MST length {inp['mst_length']:.6g}")
    if inp.get("hull_volume") is not None:
        parts.append(f"hull volume {inp['hull_volume']:.6g}")
    if inp.get("surface_volume") is not None:
        parts.append(f"surface volume {inp['surface_volume']:.6g}")
    return ", ".join(parts)


_TABLE = (("method", "method", "s"), ("vertices", "vertices", "d"), ("steiner", "steiner", "d"),
          ("tets", "tetrahedra", "d"), ("length", "total_edge_length", "g"),
          ("L/MST", "length_over_mst", "f2"), ("min dih", "min_dihedral", "g4"),
          ("max dih", "max_dihedral", "g4"), ("volume", "volume", "g"),
          ("covers", "covers", "s"), ("time_s", "time_s", "f3"), ("note", "note", "s"))


def _fmt(v, kind):
    if v is None:
        return "-"
    if kind == "g":
        return f"{v:.5g}"
    if kind == "g4":
        return f"{v:.4g}"
    if kind == "f2":
        return f"{v:.2f}"
    if kind == "f3":
        return f"{v:.3f}"
    return str(v)


def format_table(rows) -> str:
    """Aligned text table of the rows (numbers right-aligned).

    Parameters
    ----------
    rows : list of dict
        Rows with :data:`COLUMNS`.

    Returns
    -------
    str
        A header line, a rule and one line per row; a row that is not ``ok``
        shows its status before the note.
    """
    head = [h for h, _, _ in _TABLE]
    body = []
    for r in rows:
        cells = []
        for _, key, kind in _TABLE:
            v = r.get(key)
            if key == "note" and r.get("status") != "ok":
                v = f"{r.get('status')}: {v}"
            if key == "note" and v:
                v = v.splitlines()[0]
            if key == "note" and v and len(v) > 100:
                v = v[:97] + "..."
            cells.append(_fmt(v, kind) if key not in ("method", "covers", "note") else (v or ""))
        body.append(cells)
    widths = [max([len(head[i])] + [len(b[i]) for b in body]) for i in range(len(head))]
    left = {"method", "covers", "note"}

    def line(cells):
        return "  ".join(c.ljust(widths[i]) if head[i] in left else c.rjust(widths[i])
                         for i, c in enumerate(cells)).rstrip()

    return "\n".join([line(head), "  ".join("-" * w for w in widths)] + [line(b) for b in body])


_PANELS = (("tetrahedra", "tetrahedra", True), ("length_over_mst", "total edge length / MST", True),
           ("min_dihedral", "min dihedral angle (deg)", False),
           ("max_dihedral", "max dihedral angle (deg)", False),
           ("volume", "covered volume", False), ("time_s", "time (s)", True))


def plot_results(rows, path, title="") -> str:
    """Bar charts of the measured rows, one panel per figure of merit.

    Parameters
    ----------
    rows : list of dict
        Rows with :data:`COLUMNS`; rows that are not ``ok`` show their status.
    path : path
        The PNG file written.
    title : str
        Figure title (after ``compare3d --``); empty: none.

    Returns
    -------
    str
        ``path``.

    Raises
    ------
    ImportError
        When matplotlib is missing (extra ``mwst[plot]``).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [r["method"] for r in rows]
    colours = ["#1f77b4" if r["method"].startswith("ndtree") else
               ("#2ca02c" if "Delaunay" in r["method"] else "#d62728") for r in rows]
    fig, axes = plt.subplots(2, 3, figsize=(15, 7.5), constrained_layout=True)
    y = np.arange(len(rows))
    for ax, (key, what, log) in zip(axes.ravel(), _PANELS):
        vals = [r.get(key) if r.get("status") == "ok" else None for r in rows]
        ok = [v is not None and (v > 0 or not log) for v in vals]
        ax.barh(y[ok], [v for v, k in zip(vals, ok) if k], color=[c for c, k in zip(colours, ok)
                                                                   if k])
        for i, (v, k) in enumerate(zip(vals, ok)):
            if k:
                ax.text(v, i, f" {v:.3g}", va="center", fontsize=8)
            else:
                ax.text(0.02, i, rows[i].get("status", "-"), va="center", fontsize=8,
                        transform=ax.get_yaxis_transform(), color="0.4")
        if log and any(ok):
            ax.set_xscale("log")
        ax.set_yticks(y)
        ax.set_yticklabels(labels if ax in axes[:, 0] else [""] * len(labels), fontsize=8)
        ax.invert_yaxis()
        ax.set_title(what, fontsize=10)
        ax.margins(x=0.25)
    if title:
        fig.suptitle(f"compare3d -- {title}", fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
