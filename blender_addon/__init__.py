"""MWST Quadtree Triangulation: Eppstein's quadtree / octree triangulations in Blender.

A Blender extension (``blender_manifest.toml``) that also loads as a legacy add-on
(``bl_info``).  It has no geometry of its own: :mod:`.core` converts between
Blender's arrays and the installed packages ``ndtree`` and ``planar`` (bundled as a
wheel in the extension zip), :mod:`.mesh_io` moves arrays in and out of meshes with
``foreach_get`` / ``foreach_set``, :mod:`.operators` holds ``object.mwst_triangulate``
(Object menu) and :mod:`.panel` the sidebar tab "MWST".
"""

bl_info = {
    "name": "MWST Quadtree Triangulation",
    "author": "mwst developers",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "View3D > Object > MWST Triangulate; View3D > Sidebar > MWST",
    "description": "Quadtree and octree triangulations with provably short edges (Eppstein)",
    "category": "Mesh",
}

if "bpy" in locals():  # "Reload Scripts": pick up edited submodules
    import importlib
    for _name in ("core", "mesh_io", "operators", "panel"):
        if _name in locals():
            importlib.reload(locals()[_name])

import bpy  # noqa: E402

from . import core, mesh_io, operators, panel  # noqa: E402,F401

_classes = (panel.MWST_PG_settings, operators.OBJECT_OT_mwst_triangulate, panel.VIEW3D_PT_mwst)


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.mwst_settings = bpy.props.PointerProperty(type=panel.MWST_PG_settings)
    bpy.types.VIEW3D_MT_object.append(operators.menu_func)


def unregister():
    bpy.types.VIEW3D_MT_object.remove(operators.menu_func)
    del bpy.types.Scene.mwst_settings
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
