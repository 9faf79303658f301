"""The angle experiment, kept importable under its former path: it lives in
:mod:`planar.experiment.angles` (``python -m planar experiment angles``)."""
from .experiment.angles import (ANGLE_SIZES, COLUMNS, QUICK_ANGLE_SIZES, covered_area, format_rows,
                                main, run_angles)

__all__ = ["run_angles", "ANGLE_SIZES", "QUICK_ANGLE_SIZES", "covered_area", "format_rows", "main",
           "COLUMNS"]
