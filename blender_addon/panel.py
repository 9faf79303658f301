"""The sidebar (N-panel) tab "MWST": the run options, stored on the scene, and a Run button.

The panel's settings live in ``scene.mwst_settings`` (so they are saved with the
file); the button passes them to ``object.mwst_triangulate``, which stays usable on
its own (Object menu, F3 search, scripts) with its own redo panel.
"""
from __future__ import annotations

import bpy

from .operators import MWSTOptions, OBJECT_OT_mwst_triangulate, OPTION_NAMES, draw_options

__all__ = ["MWST_PG_settings", "VIEW3D_PT_mwst"]

# Figures the operator stores on the objects it makes, shown for the active object.
_STAT_LABELS = (("mwst_variant", "Variant"), ("mwst_n", "Points"), ("mwst_steiner", "Steiner points"),
                ("mwst_total_edge_length", "Edge length"), ("mwst_mst_length", "MST length"),
                ("mwst_ratio", "Ratio"), ("mwst_seconds", "Seconds"))


class MWST_PG_settings(MWSTOptions, bpy.types.PropertyGroup):
    """The panel's copy of the operator options."""


class VIEW3D_PT_mwst(bpy.types.Panel):
    bl_label = "MWST Triangulation"
    bl_idname = "VIEW3D_PT_mwst"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "MWST"
    bl_context = "objectmode"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.mwst_settings
        col = layout.column()
        draw_options(col, settings)
        op = layout.operator(OBJECT_OT_mwst_triangulate.bl_idname, text="Triangulate",
                             icon="MOD_TRIANGULATE")
        for name in OPTION_NAMES:
            setattr(op, name, getattr(settings, name))
        obj = context.active_object
        if obj is not None and "mwst_n" in obj:
            box = layout.box()
            box.label(text=f"Result of '{obj.get('mwst_source', '?')}'")
            for key, label in _STAT_LABELS:
                if key in obj:
                    value = obj[key]
                    text = f"{value:.6g}" if isinstance(value, float) else str(value)
                    box.label(text=f"{label}: {text}")
