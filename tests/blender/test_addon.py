# Headless test of the Blender add-on (run by tests/blender/run_test.sh inside `blender -b`): installs the
# zip into a throw-away user scripts dir, imports two BVH clips onto one armature as two actions, trains
# a tiny model through the add-on's Train operator, blends, generates and reconstructs, and checks the
# new actions: same armature, frame counts from the map, the blend's first frames close to the first
# clip (tolerance below), every frame of the blend placing the bones where FK of the CLI's BVH puts its
# joints, the BVH-to-pose conversion exact on a round trip, CLI errors raised, and
# the modal operator's progress in the status bar and Esc stopping the CLI, which saves its model (143).
import argparse
import importlib.util
import math
import os
import re
import subprocess
import sys
import time
import types

import bpy

T0 = time.monotonic()
argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ap = argparse.ArgumentParser()
ap.add_argument("--zip", required=True)
ap.add_argument("--skelblend", required=True)
ap.add_argument("--data", required=True)
ap.add_argument("--work", required=True)
args = ap.parse_args(argv)

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)
    return cond


# Debian's Blender 3.4 BVH importer needs its 'rU' open mode fixed under Python 3.11 (blender/bvh_open_fix.py).
# Loaded from its file, not through sys.path: the blender/ folder on the path would shadow the installed
# add-on with the checkout's copy.
_fix_dir = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "blender")
_spec = importlib.util.spec_from_file_location("bvh_open_fix", os.path.join(_fix_dir, "bvh_open_fix.py"))
bvh_open_fix = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bvh_open_fix)
bvh_open_fix.install()

# An empty scene first: reading factory settings later would unregister the add-on again.
bpy.ops.wm.read_factory_settings(use_empty=True)

# ---- install the zip as a user would (Preferences > Add-ons > Install), then enable it -------------
import addon_utils  # noqa: E402

bpy.ops.preferences.addon_install(filepath=args.zip, overwrite=True)
addon_utils.enable("skelblend_addon", default_set=True, handle_error=None)
import skelblend_addon  # noqa: E402
from skelblend_addon import bvh as sbvh  # noqa: E402
from skelblend_addon import cli as scli  # noqa: E402

installed = os.path.realpath(skelblend_addon.__file__)
check(installed.startswith(os.path.realpath(os.environ["BLENDER_USER_SCRIPTS"])),
      "the add-on runs from the installed zip (%s)" % installed)
check(hasattr(bpy.types, "SKELBLEND_PT_train") and "skelblend_addon" in bpy.context.preferences.addons,
      "the add-on is registered")
bpy.context.preferences.addons["skelblend_addon"].preferences.executable = args.skelblend

# ---- progress parsing on the CLI's two formats (tools/progress.cpp) ---------------------------------
p = scli.parse_progress(" 51.2% group 1/2 [1,2] it 2/2 0.79 it/s | D 1.7480 gp 1.8141 ETA 1:02")
check(p is not None and abs(p[0] - 0.512) < 1e-9 and p[1] == 62.0, "progress line parsed: %r" % (p,))
p = scli.parse_progress("\r[####................]  20.0% group 1/4 [0] it 60/300 ETA ?")
check(p is not None and abs(p[0] - 0.2) < 1e-9 and p[1] is None, "terminal bar parsed: %r" % (p,))
check(scli.parse_progress("[train] memory: about 137 MiB needed") is None, "other lines are not progress")
check(scli.build_map([(0, 2.0, "SMOOTH", 0.5), (1, 1.0, "CUT", 0.5)]) == "0:2s,smooth:0.5s,1:1s",
      "map text from the panel's segments")

# ---- the scene: one armature, two actions -----------------------------------------------------------
scene = bpy.context.scene
bandai = os.path.join(args.data, "bandai-namco-1")
two_clips = os.path.isdir(bandai)
if two_clips:
    # Two clips onto one armature (a walk and a run, 30 fps): the second import's action is moved over
    # and its armature deleted.
    bpy.ops.import_anim.bvh(filepath=os.path.join(bandai, "dataset-1_walk_normal_001.bvh"), update_scene_fps=True)
    arm = bpy.context.object
    first = arm.animation_data.action
    bpy.ops.import_anim.bvh(filepath=os.path.join(bandai, "dataset-1_run_happy_001.bvh"), update_scene_fps=True)
    other = bpy.context.object
    second = other.animation_data.action
    bpy.data.objects.remove(other)
    source = "Bandai-Namco walk + run"
else:
    # One CMU clip (120 fps) cut into two frame ranges (Debian's assimp-testmodels).
    bpy.ops.import_anim.bvh(filepath=os.path.join(args.data, "01_01.bvh"), update_scene_fps=True)
    arm = bpy.context.object
    first = arm.animation_data.action
    second = first.copy()
    source = "CMU 01_01 in two ranges"
first.name, second.name = "clip_a", "clip_b"
# 2 s of each: a quick model on 60 + 60 frames at 30 fps.
fps = scene.render.fps / scene.render.fps_base
n_src = int(round(2.0 * fps))
off_b = 0 if two_clips else n_src
for a, off in ((first, 0), (second, off_b)):
    a.use_frame_range = True
    a.frame_start, a.frame_end = 1 + off, off + n_src
arm.animation_data.action = first
bpy.context.view_layer.objects.active = arm
arm.select_set(True)
print("scene: %s, %d bones, %.0f fps, %d source frames per action" % (source, len(arm.data.bones), fps, n_src))
bpy.ops.wm.save_as_mainfile(filepath=os.path.join(args.work, "scene.blend"))

# ---- train through the panel's operators -----------------------------------------------------------
s = arm.skelblend
bpy.ops.skelblend.clip_add(all_actions=True)
check([c.action.name for c in s.clips] == ["clip_a", "clip_b"], "both actions in the training list")
s.preset = "quick"
s.iterations = int(os.environ.get("SKELBLEND_BLENDER_ITERS", "60"))
s.extra_args = os.environ.get("SKELBLEND_BLENDER_ARGS", "--set stages=1 --set critic_steps=1")
t = time.monotonic()
res = bpy.ops.skelblend.train()
train_s = time.monotonic() - t
check(res == {"FINISHED"}, "train finished (%.1f s)" % train_s)
model = bpy.path.abspath(s.model_path)
check(os.path.dirname(model) == os.path.dirname(bpy.data.filepath) and os.path.isfile(model),
      "the model is saved next to the .blend: %s" % model)

# ---- blend: a new action on the same armature, named after the map ---------------------------------
n_objects = len(bpy.data.objects)
for action, secs in ((first, 1.0), (second, 1.0)):
    bpy.ops.skelblend.segment_add()
    seg = s.segments[-1]
    seg.action, seg.seconds, seg.transition, seg.transition_seconds = action, secs, "SMOOTH", 0.5
s.map_name = "a_to_b"
s.blend_seed = 3
res = bpy.ops.skelblend.blend()
check(res == {"FINISHED"}, "blend finished")
blend = bpy.data.actions.get("a_to_b")
check(blend is not None and arm.animation_data.action == blend, "the blend is the armature's new action")
check(len(bpy.data.objects) == n_objects, "no second armature was made")


def key_count(action):
    fc = action.fcurves.find('pose.bones["%s"].rotation_euler' % arm.data.bones[0].name)
    return len(fc.keyframe_points) if fc else 0


step = fps / 30.0
check(key_count(blend) == 30 + 15 + 30, "blend: 1 s + 0.5 s + 1 s = 75 frames at 30 fps (%d keys)" % key_count(blend))
fc = blend.fcurves[0]
check(abs(fc.keyframe_points[1].co.x - fc.keyframe_points[0].co.x - step) < 1e-6,
      "keys are %.0f scene frames apart (%.0f fps scene, 30 fps model)" % (step, fps))


def poses(action, start, frames):
    """Per frame: each bone's armature-space matrix (head and rotation), evaluated by Blender."""
    arm.animation_data.action = action
    out = []
    for i in range(frames):
        scene.frame_set(int(round(start + i * step)))
        out.append({b.name: b.matrix.copy() for b in arm.pose.bones})
    return out


# The pose, free of where the rig stands and which way it faces: every joint's rotation against its
# parent, except the roots and the bone that carries the travel (its location moves in the clip).
def moving(action):
    names = set()
    for fc in action.fcurves:
        if fc.data_path.endswith(".location"):
            vals = [k.co.y for k in fc.keyframe_points]
            if vals and max(vals) - min(vals) > 1e-6:
                names.add(fc.data_path.split('"')[1])
    return names


skip = moving(first) | {b.name for b in arm.data.bones if b.parent is None}
posed = [b.name for b in arm.data.bones if b.name not in skip]


def local_rotations(action, start, frames):
    arm.animation_data.action = action
    out = []
    for i in range(frames):
        scene.frame_set(int(round(start + i * step)))
        out.append({n: arm.pose.bones[n].matrix_basis.to_quaternion() for n in posed})
    return out


def mean_angle(pa, pb):
    """Mean geodesic angle between two pose sequences' joint rotations, in degrees."""
    tot = [math.degrees(fa[n].rotation_difference(fb[n]).angle) for fa, fb in zip(pa, pb) for n in fa]
    return sum(tot) / len(tot)


k = 10
ref_a = local_rotations(first, first.frame_start, k)
ref_b = local_rotations(second, second.frame_start, k)
got = local_rotations(blend, s.frame_start, k)
d_a, d_b, d_ab = mean_angle(got, ref_a), mean_angle(got, ref_b), mean_angle(ref_a, ref_b)
# A model trained for seconds plays the first clip's style, not its exact frames (the blend draws fresh
# noise): its first frames must be nearer the first clip's poses than the second's, and within
# TOLERANCE degrees of them on average (the two clips are D_AB apart; a wrong rotation order, axis or
# rest-matrix conversion is far more).
TOLERANCE = float(os.environ.get("SKELBLEND_BLENDER_TOLERANCE", "25"))
check(d_a < TOLERANCE and d_a < d_b,
      "the blend's first %d frames match the first clip: %.1f deg mean joint rotation difference (tolerance %.0f; "
      "%.1f to the second clip; the clips are %.1f apart) over %d joints" % (k, d_a, TOLERANCE, d_b, d_ab, len(posed)))

# ---- every frame of the blend is the CLI's motion: bone heads against FK of the BVH it wrote ---------
# The same command again (its output is a function of model, map and seed) into a file the test keeps; an
# FK written here, not the add-on's parser, places each joint: p = p_parent + G_parent offset (or its
# position channels), G = G_parent R(channels in order). Blender's pose-bone heads (armature space, the
# BVH's space) at every key must agree within POS_TOL of the rig's height: a wrong rotation order, rest
# matrix or location on any frame moves joints by centimetres on a rig in cm.


def read_bvh_fk(path):
    """Per frame {joint: world position} of a BVH, by its own hierarchy and channels."""
    with open(path) as f:
        tok = f.read().split()
    joints, stack, order, i, pending = [], [], [], 0, None
    while tok[i].upper() != "MOTION":
        t = tok[i].upper()
        if t in ("ROOT", "JOINT"):
            pending = {"name": tok[i + 1], "parent": stack[-1] if stack else None, "channels": []}
            joints.append(pending)
            i += 2
        elif t == "END":
            pending = "end"
            i += 2
        elif t == "{":
            stack.append(pending)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            if stack[-1] != "end":
                stack[-1]["offset"] = [float(v) for v in tok[i + 1:i + 4]]
            i += 4
        elif t == "CHANNELS":
            n = int(tok[i + 1])
            stack[-1]["channels"] = tok[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    n_frames, i = int(tok[i + 2]), i + 6  # MOTION Frames: N Frame Time: T
    width = sum(len(j["channels"]) for j in joints)
    values = [float(v) for v in tok[i:i + n_frames * width]]
    from mathutils import Matrix, Vector

    out = []
    for f in range(n_frames):
        row, c, world = values[f * width:(f + 1) * width], 0, {}
        for j in joints:
            pos, rot = Vector(j["offset"]), Matrix.Identity(3)
            for ch in j["channels"]:
                v = row[c]
                c += 1
                if ch.lower().endswith("position"):
                    pos["XYZ".index(ch[0].upper())] = v
                else:
                    rot = rot @ Matrix.Rotation(math.radians(v), 3, ch[0].upper())
            if j["parent"] is None:
                world[j["name"]] = (pos, rot)
            else:
                pp, pr = world[j["parent"]["name"]]
                world[j["name"]] = (pp + pr @ pos, pr @ rot)
        out.append({n: p for n, (p, _) in world.items()})
    return out


cli_bvh = os.path.join(args.work, "blend_cli.bvh")
subprocess.run([args.skelblend, "blend", model, "--map", blend["skelblend_map"], "-o", cli_bvh, "--seed", "3",
                "--force"], check=True, stdout=subprocess.DEVNULL)
fk = read_bvh_fk(cli_bvh)
arm.animation_data.action = blend
# The rig's size: the largest distance between two joints below the root in the first frame (its rest
# pose may lie flat, and a static root such as Bandai's joint_Root stays at the origin).
body = list(fk[0].values())[1:]
rig_h = max((p - q).length for p in body for q in body)
POS_TOL = 1e-4
worst, worst_at = 0.0, None
for f, frame in enumerate(fk):
    t = s.frame_start + f * step
    scene.frame_set(int(math.floor(t)), subframe=t - math.floor(t))
    for name, p in frame.items():
        d = (arm.pose.bones[name].head - p).length
        if d > worst:
            worst, worst_at = d, (f, name)
check(len(fk) == key_count(blend) and worst < POS_TOL * rig_h,
      "all %d frames of the blend: bone heads = FK of the CLI's BVH within %.0e of the rig's size %.1f "
      "(max difference %.2e at frame %s)" % (len(fk), POS_TOL, rig_h, worst, worst_at))

# ---- the BVH -> pose conversion is exact on a round trip --------------------------------------------
path = os.path.join(args.work, "roundtrip.bvh")
skelblend_addon.ops.export_action(bpy.context, arm, first, path)
data = sbvh.parse(path)
rt, missing, unmatched = sbvh.apply_to_armature(arm, data, "roundtrip", first.frame_start, fps)
check(not missing and not unmatched and len(data.frames) == n_src,
      "round trip: every bone, %d frames" % len(data.frames))
step_saved, step = step, 1.0  # the exported clip keeps the scene's frame rate
pa, pb = poses(first, first.frame_start, 12), poses(rt, first.frame_start, 12)
step = step_saved
err = max(abs(x - y) for fa, fb in zip(pa, pb) for n in fa for ra, rb in zip(fa[n], fb[n]) for x, y in zip(ra, rb))
check(err < 1e-3, "round trip: armature-space bone matrices equal within 1e-3 (max difference %.2e)" % err)

# ---- generate and reconstruct from the same panel ----------------------------------------------------
s.motion, s.gen_seconds, s.gen_count, s.gen_seed = second, 1.0, 2, 5
check(bpy.ops.skelblend.generate() == {"FINISHED"}, "generate finished")
made = [bpy.data.actions.get("clip_b_var5"), bpy.data.actions.get("clip_b_var6")]
check(all(made) and all(key_count(a) == 30 for a in made), "generate: two 1 s variations of clip_b")
check(bpy.ops.skelblend.reconstruct() == {"FINISHED"}, "reconstruct finished")
rec = bpy.data.actions.get("clip_b_reconstructed")
check(rec is not None and key_count(rec) == 60, "reconstruct: clip_b's 60 frames")

# ---- a CLI error reaches the user: a damaged model file -----------------------------------------------
bad = os.path.join(args.work, "bad.skb")
with open(bad, "wb") as f:
    f.write(b"not a model")
s.model_path = bad
try:
    bpy.ops.skelblend.blend()
    check(False, "a damaged model is reported as an error")
except RuntimeError as e:
    msg = str(e)
    check("exited with code 1" in msg and "bad.skb" in msg, "the CLI's error is reported: %s" % msg.strip()[:300])
s.model_path = model

# ---- the panels draw: every property and operator they name exists (a layout that checks the names) ----
from skelblend_addon import ui as sui  # noqa: E402

bad_names = []
op_ids = {c.bl_idname for c in skelblend_addon.ops._classes}


class CheckingLayout:
    def __getattr__(self, name):  # row, column, box, label, separator, ... and their attributes
        return lambda *a, **k: CheckingLayout()

    def __setattr__(self, name, value):
        pass

    def prop(self, data, name, **k):
        if name not in data.bl_rna.properties:
            bad_names.append("%s.%s" % (type(data).__name__, name))

    def operator(self, idname, **k):
        if idname not in op_ids:
            bad_names.append(idname)
        return CheckingLayout()

    def template_list(self, listtype, list_id, data, propname, active_data, active_propname, **k):
        for n in (propname, active_propname):
            if n not in data.bl_rna.properties:
                bad_names.append(n)
        if not hasattr(bpy.types, listtype):
            bad_names.append(listtype)


for panel in (sui.SKELBLEND_PT_train, sui.SKELBLEND_PT_blend, sui.SKELBLEND_PT_variations):
    panel.draw(types.SimpleNamespace(layout=CheckingLayout()), bpy.context)
for i, item in enumerate(s.segments):
    sui.SKELBLEND_UL_segments.draw_item(None, bpy.context, CheckingLayout(), s, item, 0, s, "segment_index", i)
for i, item in enumerate(s.clips):
    sui.SKELBLEND_UL_clips.draw_item(None, bpy.context, CheckingLayout(), s, item, 0, s, "clip_index", i)
check(not bad_names, "the panels name only existing properties and operators %s" % bad_names)

# ---- the modal path (a window's event loop, which blender -b has not): progress into the status bar,
# then Esc. The operator's own modal() is driven with timer events and a stand-in context; Esc must send
# SIGTERM, and the CLI then saves its model and exits 143. Five one-stage groups of 3 iterations: the end
# of the first prints a progress line at once, the others keep the CLI busy for Esc.

clips = []
for a in (first, second):
    clips.append(os.path.join(args.work, a.name + ".bvh"))
    skelblend_addon.ops.export_action(bpy.context, arm, a, clips[-1])
cancel_model = os.path.join(args.work, "cancelled.skb")


class ModalTrain(skelblend_addon.ops._CliOperator):
    cancelled_message = skelblend_addon.ops.SKELBLEND_OT_train.__dict__["cancelled_message"]


reports, texts = [], []
op = ModalTrain()
op.report = lambda level, msg: reports.append((set(level), msg))
op._model, op._tmp = cancel_model, None
op._job = scli.Job([args.skelblend, "train"] + clips + ["-o", cancel_model, "--iters", "3", "--set", "stages=5",
                                                       "--set", "group_size=1", "--up-axis", "z"], "train")
op._timer = None
wm = types.SimpleNamespace(skelblend_progress=0.0, skelblend_status="", event_timer_remove=lambda t: None)
ctx = types.SimpleNamespace(window_manager=wm, workspace=types.SimpleNamespace(status_text_set=texts.append),
                            screen=None)
timer = types.SimpleNamespace(type="TIMER", value="NOTHING")
skelblend_addon.ops._running["job"] = op._job
deadline, result = time.monotonic() + 120, None
while time.monotonic() < deadline and not any(t and "group 1/" in t for t in texts):
    result = op.modal(ctx, timer)
    time.sleep(0.1)
check(any(t and t.startswith("skelblend train:") and re.search(r"\d% group 1/\d it \d/3, ETA", t) for t in texts),
      "modal: the status bar shows the CLI's progress: %r" % [t for t in texts if t][-1:])
check(op.modal(ctx, types.SimpleNamespace(type="ESC", value="PRESS")) == {"RUNNING_MODAL"} and op._job.cancelled,
      "modal: Esc cancels")
while time.monotonic() < deadline and result != {"CANCELLED"} and result != {"FINISHED"}:
    result = op.modal(ctx, timer)
    time.sleep(0.1)
rc = op._job.returncode
check(result == {"CANCELLED"} and rc == 143 and os.path.isfile(cancel_model) and texts[-1] is None,
      "modal: the CLI stopped (exit code %s), saved its model (%s), the status bar is restored" %
      (rc, os.path.isfile(cancel_model)))
check(any("WARNING" in lv and "cancelled" in msg for lv, msg in reports), "modal: reported: %r" % reports)

# The scene with its new actions, for a look or a picture (blender/render_strip.py), when asked for.
if os.environ.get("SKELBLEND_BLENDER_SAVE"):
    arm.animation_data.action = blend
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(os.environ["SKELBLEND_BLENDER_SAVE"]), copy=True)
print("blender add-on test: %d failure(s), %.1f s (training %.1f s)" % (len(failures), time.monotonic() - T0, train_s))
if failures:
    raise SystemExit("failed: " + "; ".join(failures))
