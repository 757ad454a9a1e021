# skelblend add-on for Blender >= 3.4: train a skelblend model on actions of one armature, then blend,
# vary and reconstruct them back onto that armature as new actions. It drives the installed `skelblend`
# command line (docs/blender.md). Checked by tests/blender/test_addon.py.
bl_info = {
    "name": "skelblend",
    "author": "skelblend authors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "3D Viewport > Sidebar (N) > skelblend",
    "description": "Blend an armature's actions with a skelblend model (train, blend, generate, reconstruct)",
    "category": "Animation",
}

if "bpy" in locals():  # Reload Scripts (F8): pick up edited modules
    import importlib

    for _m in (cli, bvh, prefs, props, ops, ui):  # noqa: F821
        importlib.reload(_m)
else:
    from . import cli, bvh, prefs, props, ops, ui  # noqa: F401

import bpy  # noqa: E402,F401 (its presence in this namespace is how a reload is told from a first load)

_modules = (prefs, props, ops, ui)


def register():
    for m in _modules:
        m.register()


def unregister():
    for m in reversed(_modules):
        m.unregister()
