# Debian's Blender 3.4 BVH importer opens files with mode 'rU', which Python 3.11 refuses. Scripts that import
# BVH clips in Blender (tests/blender/test_addon.py, blender/screenshot_panel.py) call install() first: it
# drops the 'U' at run time, so Blender itself is not edited.
import builtins

_open = builtins.open


def _open_without_u(file, mode="r", *a, **k):
    if isinstance(mode, str) and "U" in mode:
        mode = mode.replace("U", "") or "r"
    return _open(file, mode, *a, **k)


def install():
    builtins.open = _open_without_u
