"""The result files of the Theorem 10 experiment: ``theorem10.csv`` (one line per
run record), ``theorem10.json`` (settings, environment, records, fits and file
names) and the two PNGs of :mod:`ndtree.experiment.plots`."""
from __future__ import annotations

import os
import platform

import numpy as np

from .._results import write_csv, write_json
from .plots import plot_results
from .settings import COLUMNS

__all__ = ["environment", "write_files"]


def environment() -> dict:
    """The software and machine the experiment ran on, for the JSON file.

    Returns
    -------
    dict
        Python, numpy and scipy versions, the platform string and the CPU count.
    """
    import scipy

    return {"python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "platform": platform.platform(),
            "cpu_count": os.cpu_count()}


def write_files(result, rows, fits, out, *, plot, quiet, stdout) -> None:
    """Write ``theorem10.csv``, ``theorem10.json`` and (with ``plot``) the PNGs into ``out``.

    ``result["files"]`` is set to the paths written before the JSON file is
    written, so that the JSON names its companions.

    Parameters
    ----------
    result : dict
        The JSON content (:func:`ndtree.experiment.run_experiment`); its
        ``files`` entry is replaced.
    rows : list of dict
        The run records (the CSV lines).
    fits : dict
        :func:`ndtree.experiment.fits.fit` of the records, for the plots.
    out : path
        Output folder (created).
    plot : bool
        Draw the PNGs; without matplotlib they are left out with a message.
    quiet : bool
        Print nothing.
    stdout : text stream
        Where the messages go.

    Returns
    -------
    None
        The files are the result; ``result["files"]`` names them.
    """
    os.makedirs(out, exist_ok=True)
    csv_path = os.path.join(out, "theorem10.csv")
    json_path = os.path.join(out, "theorem10.json")
    result["files"] = {"csv": csv_path, "json": json_path}
    if plot:
        try:
            pngs = plot_results(rows, fits, out)
        except ImportError:
            pngs = None
            if not quiet:
                print("matplotlib is not installed: wrote CSV and JSON but no PNG; "
                      "install the extra mwst[plot] (pip install 'mwst[plot]')", file=stdout)
        if pngs:
            result["files"].update(pngs)
    write_csv(csv_path, COLUMNS, rows)
    write_json(result, json_path)
    if not quiet:
        print("", file=stdout)
        for k, v in result["files"].items():
            print(f"wrote {k:8s} {v}", file=stdout)
