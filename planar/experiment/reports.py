"""The text output of an experiment: its table as aligned text or Markdown, the fits'
verdicts, the timings and skipped runs, and the Markdown section of
docs/planar_experiments.md."""
from __future__ import annotations

import math

import numpy as np

from .defaults import (CONSTRUCTIONS, DEFAULT_GREEDY_MAX, DEFAULT_IMPROVE_TIME, DEFAULT_MWT_MAX,
                       DEFAULT_SEEDS, DEFAULT_SIZES, DEFAULT_TIME_BUDGET, EXPERIMENTS,
                       QUICK_IMPROVE_TIME, QUICK_SEEDS, QUICK_SIZES)
from .tables import summary_rows, table_columns

__all__ = ["format_table", "format_fits", "format_markdown"]


def _fmt(v, kind):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if kind == "d":
        return str(int(v)) if not isinstance(v, str) else v
    if kind == "s":
        return str(v)
    if kind == "g":
        return f"{v:.5g}"
    if kind == "g3":
        return f"{v:.3g}"
    if kind.startswith("f"):
        return f"{v:.{int(kind[1:])}f}"
    return str(v)


def _render(columns, rows, markdown=False, note_width=70):
    head = [h for _, h, _ in columns]
    body = []
    for r in rows:
        cells = []
        for key, _, kind in columns:
            c = _fmt(r.get(key), kind)
            if key == "note" and len(c) > note_width:
                c = c[:note_width - 3] + "..."
            cells.append(c)
        body.append(cells)
    left = {i for i, (_, _, kind) in enumerate(columns) if kind == "s"}
    if markdown:
        lines = ["| " + " | ".join(head) + " |",
                 "|" + "|".join(":---" if i in left else "---:" for i in range(len(head))) + "|"]
        lines += ["| " + " | ".join(c.replace("|", "/") for c in b) + " |" for b in body]
        return "\n".join(lines)
    widths = [max([len(head[i])] + [len(b[i]) for b in body]) for i in range(len(head))]

    def line(cells):
        return "  ".join(c.ljust(widths[i]) if i in left else c.rjust(widths[i])
                         for i, c in enumerate(cells)).rstrip()

    return "\n".join([line(head), "  ".join("-" * w for w in widths)] + [line(b) for b in body])


_SUMMARY_COLUMNS = [("n", "n", "d"), ("method", "method", "s"), ("seeds", "seeds", "d"),
                    ("length", "length", "g"), ("over_delaunay", "L/Delaunay", "f3"),
                    ("over_greedy", "L/greedy", "f3"), ("over_mst", "L/MST", "f3"),
                    ("steiner", "Steiner", "f0"), ("triangles", "triangles", "f0"),
                    ("min_angle", "min angle", "g3"), ("max_angle", "max angle", "f2"),
                    ("time_s", "time_s", "f3"), ("note", "note", "s")]

#: The summary's columns of the improved triangulations (before ``note``).
_IMPROVED_SUMMARY_COLUMNS = [("over_mst_improved", "L/MST imp", "f3"),
                             ("length_saved", "L saved", "f3"),
                             ("steiner_improved", "Steiner imp", "f0"),
                             ("min_angle_improved", "min angle imp", "g3"),
                             ("improve_s", "improve_s", "f3"), ("improve_stop", "improve stop", "s")]


def _display(result):
    exp = result["settings"]["experiment"]
    if exp in CONSTRUCTIONS:
        return table_columns(exp, result["settings"]["variants"]), result["table"]
    cols = list(_SUMMARY_COLUMNS)
    if result["settings"].get("improve") is not None:
        cols[-1:-1] = _IMPROVED_SUMMARY_COLUMNS
    return cols, summary_rows(result["table"])


def _seed_means(columns, table):
    """Construction tables averaged over the seeds (placements), per n."""
    out = []
    for n in sorted({t["n"] for t in table}):
        ts = [t for t in table if t["n"] == n]
        row = {"n": n, "seed": f"mean of {len(ts)}" if len(ts) > 1 else ts[0]["seed"]}
        for key, _, _ in columns:
            if key in ("n", "seed"):
                continue
            v = [t[key] for t in ts if t.get(key) is not None]
            row[key] = float(np.mean(v)) if v else None
        out.append(row)
    return out


def format_table(result, markdown: bool = False, seed_means: bool = False) -> str:
    """The experiment's table as aligned text (or Markdown).

    ``random`` and point files show the mean over seeds per (n, method), with the
    worst angles; with ``seed_means`` the constructions show the mean over the
    placements per n.

    Parameters
    ----------
    result : dict
        The result of :func:`~planar.experiment.runs.run_experiment`.
    markdown : bool
        A Markdown table instead of aligned text.
    seed_means : bool
        Constructions: one row per n, the mean over the seeds.

    Returns
    -------
    str
    """
    cols, rows = _display(result)
    if seed_means and result["settings"]["experiment"] in CONSTRUCTIONS:
        rows = _seed_means(cols, rows)
        cols = [(k, h, "s" if k == "seed" else f) for k, h, f in cols]
    return _render(cols, rows, markdown=markdown)


def _fit_lines(result):
    exp = result["settings"]["experiment"]
    f = result["fits"]
    if exp == "theorem6":
        return ["Theorem 6 fit: MWT / quadtree = a + b n / log2 n, per quadtree variant"] + \
            [f"  {e['verdict']}" for e in f["per_method"]]
    if exp == "theorem7":
        return ["Theorem 7 fit: L / MST = a + b log2 n (b per doubling of n)"] + \
            [f"  {e['verdict']}" for e in f["per_method"]]
    if exp == "theorem8":
        return (["Theorem 8 fit: MWT / boundary-Steiner = a + b log2 n",
                 f"  {f['mwt']['verdict']}",
                 "  the quadtree variants against the boundary-Steiner triangulation:"]
                + [f"  {e['verdict']}" for e in f["per_variant"]])
    lines = [f"at n = {f.get('max_n')} (mean over seeds): length relative to Delaunay / MST"]
    for t in f["at_max_n"]:
        lines.append(f"  {t['method']:14s} L/Delaunay {_fmt(t['over_delaunay'], 'f3'):>6s}  "
                     f"L/MST {_fmt(t['over_mst'], 'f3'):>6s}  Steiner {_fmt(t['steiner'], 'f0'):>7s}"
                     f"  angles {_fmt(t['min_angle'], 'g3')}..{_fmt(t['max_angle'], 'f2')}  "
                     f"time {_fmt(t['time_s'], 'f3')}s" + _improved_text(t)
                     + (f"  [{t['note']}]" if t["note"] else ""))
    return lines


def _improved_text(t):
    if t.get("over_mst_improved") is None:
        return ""
    return (f"; improved: L/MST {_fmt(t['over_mst_improved'], 'f3')}, Steiner "
            f"{_fmt(t['steiner_improved'], 'f0')}, {_fmt(t['improve_s'], 'f3')}s ({t['improve_stop']})")


def _timing_lines(result):
    lines = ["time per method (s): " + ", ".join(
        f"{m} {t['total_s']:.2f} (max {_fmt(t['max_s'], 'f2')} at n<={_fmt(t['max_n'], 'd')})"
        for m, t in result["timings"].items())]
    imp = {m: t["improve_total_s"] for m, t in result["timings"].items() if "improve_total_s" in t}
    if imp:
        lines.append("planar.improve per method (s): " + ", ".join(f"{m} {v:.2f}" for m, v in imp.items()))
    skipped = {}
    for r in result["runs"]:
        if r["status"] in ("skipped", "error"):
            skipped.setdefault((r["method"], r["status"], r["note"]), []).append(r["n"])
    for (m, st, note), ns in skipped.items():
        ns = sorted(set(ns))
        lines.append(f"{st}: {m} n={','.join(map(str, ns))}: {note[:160]}")
    return lines


def format_fits(result) -> str:
    """The fits, verdicts, timings and skipped runs as text.

    Parameters
    ----------
    result : dict
        The result of :func:`~planar.experiment.runs.run_experiment`.

    Returns
    -------
    str
    """
    return "\n".join(_fit_lines(result) + [""] + _timing_lines(result))


def _improve_options(s):
    """The command line's improve options that differ from the defaults."""
    if s["experiment"] in CONSTRUCTIONS or "improve" not in s:
        return ""
    imp = s["improve"]
    if imp is None:
        return " --no-improve"
    out = ""
    if imp["time_limit"] != (QUICK_IMPROVE_TIME if s.get("quick") else DEFAULT_IMPROVE_TIME):
        out += f" --improve-time {imp['time_limit']:g}"
    if imp.get("max_rounds") is not None:
        out += f" --improve-rounds {imp['max_rounds']}"
    return out


def format_markdown(result) -> str:
    """The table, fits and timings as a Markdown section (for docs/planar_experiments.md).

    The section starts with the command line that repeats the run (options that
    differ from the defaults only).

    Parameters
    ----------
    result : dict
        The result of :func:`~planar.experiment.runs.run_experiment`.

    Returns
    -------
    str
    """
    s = result["settings"]
    exp = s["experiment"]
    cmd = "python -m planar experiment " + (s["name"] if exp != "file" else s["file"])
    if s.get("quick"):
        cmd += " --quick"
    if exp in EXPERIMENTS:
        q = bool(s.get("quick"))
        if s["sizes"] != list((QUICK_SIZES if q else DEFAULT_SIZES)[exp]):
            cmd += " --sizes " + ",".join(map(str, s["sizes"]))
        if s["seeds"] != list((QUICK_SEEDS if q else DEFAULT_SEEDS)[exp]):
            cmd += " --seeds " + ",".join(map(str, s["seeds"]))
    for key, opt, default in (("time_budget_s", "--time-budget", DEFAULT_TIME_BUDGET),
                              ("mwt_max", "--mwt-max", DEFAULT_MWT_MAX),
                              ("greedy_max", "--greedy-max", DEFAULT_GREEDY_MAX)):
        if s.get(key) != default:
            cmd += f" {opt} {s.get(key):g}"
    if exp == "random" and s.get("dist", "uniform") != "uniform":
        cmd += f" --dist {s['dist']}"
    cmd += _improve_options(s)
    lines = [f"### {s['name']}", "", f"{result['claim']}.", "",
             f"`{cmd}` -- sizes {', '.join(map(str, s['sizes']))}; seeds "
             f"{', '.join(map(str, s['seeds']))}; variants {', '.join(s['variants'])}; "
             f"wall time {result['wall_time_s']:.1f} s with {s['jobs']} worker(s).", "",
             format_table(result, markdown=True, seed_means=True), ""]
    if s["experiment"] in CONSTRUCTIONS and len(s["seeds"]) > 1:
        lines[-2:-2] = ["Mean over the placements (seed 0 as constructed, others rotated and shifted; "
                        f"every row in `{s['name']}.csv`).", ""]
    lines += [("- " + ln.strip()) if ln.startswith("  ") else ln for ln in _fit_lines(result)]
    lines += [""] + [f"- {ln}" for ln in _timing_lines(result)] + [""]
    return "\n".join(lines)

