"""The before/after figure of ``python -m planar improve --plot``: angle histograms of
the triangulation and of its :func:`planar.improve` result, their Steiner points and
total lengths, and both meshes when they are small; matplotlib is imported only when
the figure is drawn."""
from __future__ import annotations

import numpy as np

__all__ = ["plot_improvement", "MESH_PANEL_LIMIT"]

#: Meshes with more triangles than this are not drawn (only the histograms and bars).
MESH_PANEL_LIMIT = 20_000

_BEFORE, _AFTER = "#1f77b4", "#ff7f0e"
_BINS = np.linspace(0.0, 180.0, 91)          # 2-degree bins


def _angle_panel(ax, before, after, bounds):
    """Angle histograms, each normalised to its own number of angles (the counts
    differ by orders of magnitude), with the bounds kept as vertical lines."""
    for tri, label, colour in ((before, "before", _BEFORE), (after, "after", _AFTER)):
        ang = tri.angles().ravel()
        h = np.histogram(ang, bins=_BINS)[0]
        frac = h / max(h.sum(), 1)
        ax.stairs(frac, _BINS, label=f"{label}: {len(tri.simplices)} triangles, "
                                     f"{ang.min():.3g}..{ang.max():.5g} deg" if ang.size else label,
                  color=colour, lw=1.4, fill=label == "before", alpha=0.45 if label == "before" else 1.0)
    if bounds is not None:
        for a in (a for a in bounds if 0.0 < a < 180.0):
            ax.axvline(a, color="black", lw=0.9, ls="--")
        ax.plot([], [], color="black", lw=0.9, ls="--", label=f"bounds kept: {bounds[0]:g}, {bounds[1]:g}")
    ax.set_xlim(0, 180)
    ax.set_xticks(range(0, 181, 30))
    ax.set_xlabel("triangle angle (degrees), 2-degree bins")
    ax.set_ylabel("fraction of the angles")
    ax.set_title("(a) angles before and after", fontsize="medium")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")


def _bar_panel(ax, values, title, fmt):
    bars = ax.bar(["before", "after"], values, color=[_BEFORE, _AFTER])
    for b, v in zip(bars, values):
        ax.annotate(format(v, fmt), (b.get_x() + b.get_width() / 2, b.get_height()),
                    ha="center", va="bottom", fontsize="small")
    ax.set_title(title, fontsize="medium")
    ax.margins(y=0.15)
    ax.grid(True, axis="y", alpha=0.3)


def _mesh_panel(ax, tri, title, colour):
    P, T = tri.points, tri.simplices
    ax.triplot(P[:, 0], P[:, 1], T, color=colour, lw=0.4)
    ax.plot(P[:tri.n_input, 0], P[:tri.n_input, 1], "k.", markersize=2)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize="medium")
    ax.set_xticks([])
    ax.set_yticks([])


def plot_improvement(before, after, path, *, mesh_limit: int = MESH_PANEL_LIMIT) -> str:
    """Draw the before/after figure of an improvement to ``path`` (PNG).

    Panels: (a) the angle histograms of ``before`` and ``after`` (each as fractions of
    its own angles), with the angle bounds :func:`planar.improve` kept as dashed
    lines; (b) Steiner points and (c) total edge length before and after; and, when
    neither mesh has more than ``mesh_limit`` triangles, (d) and (e) the two meshes.

    Parameters
    ----------
    before : PlanarTriangulation
        The triangulation given to :func:`planar.improve`.
    after : PlanarTriangulation
        Its result (``stats`` as :func:`planar.improve` fills it).
    path : str or os.PathLike
        The PNG file to write.
    mesh_limit : int
        Largest triangle count for which the meshes are drawn.

    Returns
    -------
    str or os.PathLike
        ``path``.

    Raises
    ------
    ImportError
        Without matplotlib (the extra ``mwst[plot]``).

    References
    ----------
    Eppstein, Approximating the Minimum Weight Steiner Triangulation, Section 6
    (removing Steiner points, local optimisation).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = after.stats
    meshes = max(len(before.simplices), len(after.simplices)) <= mesh_limit
    fig = plt.figure(figsize=(13.0, 9.5 if meshes else 4.6), constrained_layout=True)
    grid = fig.add_gridspec(2 if meshes else 1, 4, height_ratios=[1.0, 1.7] if meshes else [1.0])
    _angle_panel(fig.add_subplot(grid[0, :2]), before, after, s.get("angle_bounds"))
    _bar_panel(fig.add_subplot(grid[0, 2]), [s["steiner_before"], s["steiner_after"]],
               "(b) Steiner points", "d")
    _bar_panel(fig.add_subplot(grid[0, 3]), [s["length_before"], s["length_after"]],
               "(c) total edge length", ".4g")
    if meshes:
        a1 = fig.add_subplot(grid[1, :2])
        a2 = fig.add_subplot(grid[1, 2:], sharex=a1, sharey=a1)
        _mesh_panel(a1, before, f"(d) before: {before.n_steiner} Steiner points", _BEFORE)
        _mesh_panel(a2, after, f"(e) after: {after.n_steiner} Steiner points", _AFTER)
    moves = ", ".join(f"{k} {v}" for k, v in s["moves"].items())
    fig.suptitle(f"planar.improve on {after.variant} ({after.n_input} input points): "
                 f"{s['rounds']} rounds ({moves}), {s['improve_time']:.2f} s", fontsize="medium")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
