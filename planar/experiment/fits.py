"""The fits of the paper's claims (Theorems 6, 7, 8) from an experiment's table, each
with a one-sentence verdict; for ``random`` and point files the summary at the
largest ``n``."""
from __future__ import annotations

import numpy as np

from ndtree.experiment.fits import linear_fit

from .tables import summary_rows

__all__ = ["fit", "pairs", "format_r2"]

_NO_FIT = "fewer than two sizes measured: no fit"


def pairs(table, xkey, ykey):
    """The ``(x, y)`` values of the rows of ``table`` where ``ykey`` was measured.

    Parameters
    ----------
    table : list of dict
    xkey, ykey : str
        Column keys.

    Returns
    -------
    x, y : ndarray of float
    """
    pts = [(t[xkey], t[ykey]) for t in table if t.get(ykey) is not None]
    return np.array([p[0] for p in pts], dtype=float), np.array([p[1] for p in pts], dtype=float)


def _line(x, y):
    if len(np.unique(x)) < 2:
        return None
    return linear_fit(x, y)


def format_r2(v) -> str:
    """``R^2`` to four decimals, ``"-"`` when undefined.

    Parameters
    ----------
    v : float or None

    Returns
    -------
    str
    """
    return "-" if v is None else f"{v:.4f}"


def _slope_holds(lf):
    """A positive slope, more than two standard errors, on a good line (``R^2 > 0.9``)."""
    sig = lf["b_se"] is not None and lf["b"] > 2 * lf["b_se"]
    return bool(lf["b"] > 0 and sig and (lf["r2"] or 0) > 0.9)


# ----------------------------------------------------------------------------- Theorem 6

def _theorem6_entry(table, v):
    x, y = pairs(table, "n_over_log2n", f"mwt_over_{v}")
    xn, _ = pairs(table, "n", f"mwt_over_{v}")
    e = {"method": v, "points": int(len(x))}
    lf = _line(x, y)
    if lf is None:
        e["verdict"] = _NO_FIT
        return e
    ll = linear_fit(np.log(x), np.log(y))
    ln_ = linear_fit(xn, y)
    lln = linear_fit(np.log(xn), np.log(y))
    xq, yq = pairs(table, "n", v)
    ql = _line(np.log2(xq), yq)
    e.update(a=lf["a"], b=lf["b"], b_se=lf["b_se"], r2=lf["r2"],
             loglog_exponent=ll["b"], loglog_r2=ll["r2"],
             a_n=ln_["a"], b_n=ln_["b"], r2_n=ln_["r2"], loglog_exponent_n=lln["b"],
             length_min=float(yq.min()), length_max=float(yq.max()),
             length_slope_log2n=None if ql is None else ql["b"],
             ratio_at_max_n=float(y[x == x.max()].mean()), max_n=int(xn.max()))
    e["claim_holds"] = _slope_holds(lf)
    e["verdict"] = (f"MWT/{v} = {lf['a']:.3g} + {lf['b']:.4g} n/log2 n"
                    + (f" (slope +- {lf['b_se']:.2g}" if lf["b_se"] is not None else " (")
                    + f", R^2 {format_r2(lf['r2'])}); against n: slope {ln_['b']:.4g}, R^2 "
                    f"{format_r2(ln_['r2'])}; log-log exponent {lln['b']:.3f} against n, "
                    f"{ll['b']:.3f} against n/log2 n; MWT/{v} = {e['ratio_at_max_n']:.4g} "
                    f"at n={e['max_n']}; {v} length {yq.min():.3g}..{yq.max():.3g} "
                    f"({0.0 if ql is None else ql['b']:+.3g} per doubling of n): "
                    + ("MWT/quadtree grows like n/log n or faster, as Theorem 6 says"
                       if e["claim_holds"] else "does NOT show the claimed growth"))
    return e


def _fit_theorem6(table, V):
    return {"per_method": [_theorem6_entry(table, v) for v in V]}


# ----------------------------------------------------------------------------- Theorem 7

def _theorem7_entry(table, m):
    key = "mwt_over_mst" if m == "mwt" else f"{m}_over_mst"
    x, y = pairs(table, "log2n", key)
    e = {"method": m, "points": int(len(x))}
    lf = _line(x, y)
    if lf is None:
        e["verdict"] = _NO_FIT
        return e
    xs = np.unique(x)
    upper = xs[len(xs) // 2:] if len(xs) >= 6 else xs
    sel = np.isin(x, upper)
    hi = _line(x[sel], y[sel])
    e.update(a=lf["a"], b=lf["b"], b_se=lf["b_se"], r2=lf["r2"],
             upper_from_n=int(round(2 ** upper[0])), b_upper=None if hi is None else hi["b"],
             a_upper=None if hi is None else hi["a"],
             r2_upper=None if hi is None else hi["r2"],
             b_upper_se=None if hi is None else hi["b_se"],
             ratio_log_min_n=float((y / x)[x == x.min()].mean()),
             ratio_log_max_n=float((y / x)[x == x.max()].mean()),
             min_n=int(round(2 ** x.min())), max_n=int(round(2 ** x.max())))
    e["claim_holds"] = _slope_holds(lf)
    name = "MWT" if m == "mwt" else m
    up = "" if hi is None or len(xs) < 6 else \
        f"; slope {hi['b']:.3g} (R^2 {format_r2(hi['r2'])}) for n >= {e['upper_from_n']}"
    e["verdict"] = (f"{name}/MST = {lf['a']:.3g} + {lf['b']:.3g} log2 n"
                    + (f" (+- {lf['b_se']:.2g}" if lf["b_se"] is not None else " (")
                    + f", R^2 {format_r2(lf['r2'])}){up}; {name}/(MST log2 n) "
                    f"{e['ratio_log_min_n']:.3g} at n={e['min_n']} -> "
                    f"{e['ratio_log_max_n']:.3g} at n={e['max_n']}: "
                    + ("grows linearly in log n" if e["claim_holds"]
                       else "does NOT show linear growth in log n"))
    return e


def _fit_theorem7(table, V):
    return {"per_method": [_theorem7_entry(table, m) for m in ["mwt"] + V]}


# ----------------------------------------------------------------------------- Theorem 8

def _theorem8_mwt(table):
    x, y = pairs(table, "log2n", "mwt_over_boundary_steiner")
    entry = {"method": "mwt", "points": int(len(x))}
    lf = _line(x, y)
    if lf is None:
        entry["verdict"] = _NO_FIT
        return entry
    sizes = sorted({t["n"] for t in table if t["mwt_over_boundary_steiner"] is not None})
    per_n = [np.mean([t["mwt_over_boundary_steiner"] for t in table
                      if t["n"] == n and t["mwt_over_boundary_steiner"] is not None])
             for n in sizes]
    rec = [abs(t["mwt"] / t["mwt_recurrence"] - 1) for t in table if t["mwt"] is not None]
    inc = bool(all(b > a for a, b in zip(per_n, per_n[1:])))
    entry.update(a=lf["a"], b=lf["b"], b_se=lf["b_se"], r2=lf["r2"], increasing=inc,
                 recurrence_max_rel_gap=max(rec) if rec else None,
                 claim_holds=bool(inc and _slope_holds(lf)))
    entry["verdict"] = (f"MWT/boundary-Steiner = {lf['a']:.3g} + {lf['b']:.3g} log2 n"
                        + (f" (+- {lf['b_se']:.2g}" if lf["b_se"] is not None else " (")
                        + f", R^2 {format_r2(lf['r2'])}), "
                        + ("increasing" if inc else "NOT increasing") + " in n; MWT within "
                        f"{100 * entry['recurrence_max_rel_gap']:.2g}% of 1 + F(n-1)/(n-1): "
                        + ("grows like log n, as Theorem 8 says" if entry["claim_holds"]
                           else "does NOT show the claimed growth"))
    return entry


def _theorem8_variant(table, v):
    xv, yv = pairs(table, "log2n", f"{v}_over_boundary_steiner")
    e = {"method": v, "points": int(len(xv))}
    lv = _line(xv, yv)
    if lv is None:
        e["verdict"] = _NO_FIT
        return e
    e.update(a=lv["a"], b=lv["b"], b_se=lv["b_se"], r2=lv["r2"],
             ratio_min=float(yv.min()), ratio_max=float(yv.max()))
    e["verdict"] = (f"{v}/boundary-Steiner {yv.min():.3g}..{yv.max():.3g}, slope "
                    f"{lv['b']:.3g} per doubling of n (an MWST approximation: O(1))")
    return e


def _fit_theorem8(table, V):
    return {"mwt": _theorem8_mwt(table), "per_variant": [_theorem8_variant(table, v) for v in V]}


# ----------------------------------------------------------------------------- random, files

def _fit_comparison(table, V):
    summ = summary_rows(table)
    if not summ:
        return {"at_max_n": []}
    nmax = max(t["n"] for t in summ)
    return {"at_max_n": [dict(t) for t in summ if t["n"] == nmax], "max_n": nmax}


#: experiment -> fit of its table; any other experiment gets :func:`_fit_comparison`.
_FITS = {"theorem6": _fit_theorem6, "theorem7": _fit_theorem7, "theorem8": _fit_theorem8}


def fit(experiment: str, table, variants) -> dict:
    """The fits of the paper's claim from the table.

    ``theorem6``: per variant ``v``, ``MWT / v = a + b n / log2 n`` (``a, b, b_se,
    r2``), the line against ``n`` itself (``a_n, b_n, r2_n``), the log-log exponents
    of ``MWT / v`` against ``n / log2 n`` and against ``n``, and the line of ``v``'s
    own length against ``log2 n``.  (With ``x = y / log n`` the proof bounds the
    quadtree by ``O(y + x log n) = O(y)``, so the paper's ratio is ``Omega(n)``;
    ``n / log n`` is what ``x = y`` would give.  Both lines are reported.)
    ``theorem7``: per method (``mwt`` and the variants) ``L / MST = a + b log2 n``
    over all sizes and over the upper half of the sizes.  ``theorem8``: ``MWT /
    boundary-Steiner = a + b log2 n``, the largest relative gap between the MWT and
    the recurrence, and per variant the line of ``v / boundary-Steiner`` in
    ``log2 n``.  ``random``/file: the per-method summary at the largest ``n``.

    A claim holds (``claim_holds``) when the slope is positive, more than two
    standard errors, and the line's ``R^2`` exceeds 0.9 (Theorem 8 also needs the
    ratio to increase with ``n``).

    Parameters
    ----------
    experiment : str
        The experiment of the table.
    table : list of dict
        The table of :func:`~planar.experiment.tables.build_table`.
    variants : sequence of str
        The quadtree variants measured.

    Returns
    -------
    dict
        ``{"per_method": [...]}`` (Theorems 6, 7), ``{"mwt": ..., "per_variant":
        [...]}`` (Theorem 8), ``{"at_max_n": [...], "max_n": n}`` otherwise.  Every
        entry has a one-sentence ``verdict``.

    References
    ----------
    Eppstein, Approximating the Minimum Weight Steiner Triangulation, Section 4,
    Theorems 6, 7 and 8.
    """
    return _FITS.get(experiment, _fit_comparison)(table, list(variants))
