# The README's picture of the add-on's panel (docs/blender-panel.png), made without a display: Blender with
# its window under Xvfb (Debian's xvfb package; docs/blender.md has the command). Installs the add-on zip
# into a throw-away user scripts dir, imports a Bandai walk and dance onto one armature as two actions, fills
# the panel as a user would (both actions to train on, a model next to the .blend, the map walk 4 s,
# smooth 1 s, dance 6 s), opens the sidebar on the skelblend tab and saves a screenshot of the window.
#   xvfb-run -s "-screen 0 1600x1000x24" blender --factory-startup --python blender/screenshot_panel.py -- \
#     --zip ZIP --skelblend build/skelblend --data ../shared/data/bvh --model MODEL.skb --work DIR --out PNG
# MODEL is a model trained on the two clips (the panel lists its motions). Exits 1 if the shot is not written.
import argparse
import importlib.util
import os
import shutil
import sys

import bpy

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ap = argparse.ArgumentParser()
for name in ("zip", "skelblend", "data", "model", "work", "out"):
    ap.add_argument("--" + name, required=True)
ap.add_argument("--tab-y", default="190")  # pixels from the sidebar's top to the add-on's tab
args = ap.parse_args(argv)

# Debian's Blender 3.4 BVH importer needs its 'rU' open mode fixed under Python 3.11 (blender/bvh_open_fix.py).
# Loaded from its file, not through sys.path: the blender/ folder on the path would shadow the installed
# add-on with the checkout's copy.
_fix_dir = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location("bvh_open_fix", os.path.join(_fix_dir, "bvh_open_fix.py"))
bvh_open_fix = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bvh_open_fix)
bvh_open_fix.install()

import addon_utils  # noqa: E402

bpy.ops.preferences.addon_install(filepath=args.zip, overwrite=True)
addon_utils.enable("skelblend_addon", default_set=True, handle_error=None)
bpy.context.preferences.addons["skelblend_addon"].preferences.executable = args.skelblend

# The default scene's cube, light and camera out of the way; then the two clips on one armature.
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o)
bandai = os.path.join(args.data, "bandai-namco-1")
bpy.ops.import_anim.bvh(filepath=os.path.join(bandai, "dataset-1_walk_normal_001.bvh"), update_scene_fps=True)
arm = bpy.context.object
walk = arm.animation_data.action
bpy.ops.import_anim.bvh(filepath=os.path.join(bandai, "dataset-1_dance-short_normal_001.bvh"), update_scene_fps=True)
other = bpy.context.object
dance = other.animation_data.action
bpy.data.objects.remove(other)
walk.name, dance.name = "walk", "dance"
arm.animation_data.action = walk
bpy.context.view_layer.objects.active = arm
arm.select_set(True)
os.makedirs(args.work, exist_ok=True)
bpy.ops.wm.save_as_mainfile(filepath=os.path.join(args.work, "walk_dance.blend"))

s = arm.skelblend
bpy.ops.skelblend.clip_add(all_actions=True)
s.preset = "quick"
model = os.path.join(args.work, "walk_dance.skb")
shutil.copyfile(args.model, model)
s.model_path = "//walk_dance.skb"
for action, secs, kind, trans in ((walk, 4.0, "SMOOTH", 1.0), (dance, 6.0, "SMOOTH", 1.0)):
    bpy.ops.skelblend.segment_add()
    seg = s.segments[-1]
    seg.action, seg.seconds, seg.transition, seg.transition_seconds = action, secs, kind, trans
s.map_name = "walk_to_dance"
s.blend_seed = 3
s.segment_index = 0


def shoot():
    win = bpy.context.window_manager.windows[0]
    for area in win.screen.areas:
        if area.type == "VIEW_3D":
            space = area.spaces.active
            space.show_region_ui = True
            region = next(r for r in area.regions if r.type == "WINDOW")
            with bpy.context.temp_override(window=win, area=area, region=region):
                bpy.ops.view3d.view_selected()
            area.tag_redraw()
    return None


def open_tab():
    # Blender 3.4 has no Python setter for a sidebar's active tab: a click on the "skelblend" tab (with
    # --enable-event-simulate). The tabs run down the sidebar's right edge, the add-on's below Item, Tool and
    # View; its centre is found from the region's geometry.
    win = bpy.context.window_manager.windows[0]
    for area in win.screen.areas:
        if area.type == "VIEW_3D":
            ui = next(r for r in area.regions if r.type == "UI")
            x = ui.x + ui.width - 10
            y = ui.y + ui.height - int(args.tab_y)
            for value in ("PRESS", "RELEASE"):
                win.event_simulate(type="LEFTMOUSE", value=value, x=x, y=y)
    return None


def save():
    win = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=win, screen=win.screen, area=win.screen.areas[0]):
        bpy.ops.screen.screenshot(filepath=args.out)
    ok = os.path.isfile(args.out)
    print("[screenshot] %s %s" % ("wrote" if ok else "could not write", args.out))
    os._exit(0 if ok else 1)


bpy.app.timers.register(shoot, first_interval=1.0)
bpy.app.timers.register(open_tab, first_interval=2.0)
bpy.app.timers.register(save, first_interval=4.0)
