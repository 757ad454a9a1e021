# Renders a motion strip of an armature's action headless (Workbench engine, `blender -b`): the posed
# rig as bone-shaped meshes at evenly spaced frames, seen from the side and laid out one after the
# other (--spread rig heights apart, the body's own travel taken out), coloured from blue (first
# frame) to red (last), for looking at a result without a display (docs/blender.md):
#   blender -b SCENE.blend --python blender/render_strip.py -- --action NAME --out strip.png [--count 9]
# Not run by the tests: what it shows is checked by eye.
import argparse
import sys

import bpy
from mathutils import Vector

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ap = argparse.ArgumentParser()
ap.add_argument("--action", required=True)
ap.add_argument("--out", required=True)
ap.add_argument("--count", type=int, default=9)
ap.add_argument("--width", type=int, default=1600)
ap.add_argument("--height", type=int, default=500)
ap.add_argument("--spread", type=float, default=0.5, help="extra sideways spacing per pose, in rig heights")
args = ap.parse_args(argv)

scene = bpy.context.scene
action = bpy.data.actions[args.action]
arms = [o for o in scene.objects if o.type == "ARMATURE"]
arm = next((o for o in arms if o.animation_data and o.animation_data.action == action), arms[0])
arm.animation_data.action = action
start, end = action.frame_range


def bone_mesh():
    """One mesh: an octahedron (Blender's bone shape) from each joint to each of its child joints, weighted
    fully to the joint, and from each leaf joint to its bone's tail (the End Site). Not Blender's own bones:
    a joint with several children gets a tail at their mean (Blender's BVH importer), so Bandai's Hips bone
    spans 4 cm between the spine above and the legs below and nothing would be drawn from the hips to the
    spine or to the upper legs (the body looked cut at the waist)."""
    me = bpy.data.meshes.new("bones")
    verts, faces, groups = [], [], {}
    for b in arm.data.bones:
        if b.parent is None:
            continue  # an importer's root bone spans from the origin to the first joint: no body part
        m = b.matrix_local.to_3x3()
        ends = [c.head_local for c in b.children] or [b.tail_local]
        for t in ends:
            h = b.head_local
            axis = t - h
            length = axis.length
            if length < 1e-6:
                continue
            # The octahedron's waist across the segment, from the bone's own axes.
            x = m.col[0].normalized()
            x = (x - axis.normalized() * x.dot(axis.normalized()))
            if x.length < 1e-3:
                x = m.col[2].normalized() - axis.normalized() * m.col[2].normalized().dot(axis.normalized())
            x = x.normalized() * 0.1 * length
            z = axis.normalized().cross(x)
            mid = h + axis * 0.2
            base = len(verts)
            verts += [h, mid + x, mid + z, mid - x, mid - z, t]
            faces += [(base, base + 1, base + 2), (base, base + 2, base + 3), (base, base + 3, base + 4),
                      (base, base + 4, base + 1), (base + 5, base + 2, base + 1), (base + 5, base + 3, base + 2),
                      (base + 5, base + 4, base + 3), (base + 5, base + 1, base + 4)]
            groups.setdefault(b.name, []).extend(range(base, base + 6))
    me.from_pydata([tuple(v) for v in verts], [], faces)
    ob = bpy.data.objects.new("bones", me)
    scene.collection.objects.link(ob)
    ob.matrix_world = arm.matrix_world
    for name, idx in groups.items():
        vg = ob.vertex_groups.new(name=name)
        vg.add(idx, 1.0, "REPLACE")
    mod = ob.modifiers.new("armature", "ARMATURE")
    mod.object = arm
    return ob


skin = bone_mesh()
heights = [(arm.matrix_world @ b.head_local).z for b in arm.data.bones]
rig_h = max(heights) - min(heights)
frames = [int(round(start + (end - start) * i / max(1, args.count - 1))) for i in range(args.count)]
# A side view: the camera looks along the rig's left-right axis (its Left*/Right* joints at rest),
# and the poses are laid out along its forward axis.
def sided(word, letter):
    def test(name):
        n = name.lower()
        return n.startswith((word, letter + "_")) or n.endswith(("_" + letter, "." + letter, word))
    return [arm.matrix_world @ b.head_local for b in arm.data.bones if test(b.name)]


left, right = sided("left", "l"), sided("right", "r")
if left and right:
    lr = (sum(right, Vector()) / len(right) - sum(left, Vector()) / len(left)).to_2d()
    side = lr.normalized() if lr.length > 1e-6 else Vector((0.0, -1.0))
else:
    side = Vector((0.0, -1.0))
# Poses go left to right in the picture: along the camera's right, which looks along -side.
along = (-side.to_3d()).cross(Vector((0.0, 0.0, 1.0))).to_2d().normalized()
def centroid():
    return arm.matrix_world @ (sum((b.head for b in arm.pose.bones), Vector()) / len(arm.pose.bones))


scene.frame_set(frames[0])
root0 = centroid()
deps = bpy.context.evaluated_depsgraph_get()
snaps = []
for i, f in enumerate(frames):
    scene.frame_set(f)
    ev = skin.evaluated_get(deps)
    me = bpy.data.meshes.new_from_object(ev)
    ob = bpy.data.objects.new("pose_%d" % f, me)
    scene.collection.objects.link(ob)
    ob.matrix_world = skin.matrix_world
    # The body's own horizontal travel is taken out, so the poses are evenly spaced whatever the motion.
    scene.frame_set(f)
    travel = (centroid() - root0).to_2d()
    ob.location += (along * (args.spread * rig_h * i) - travel).to_3d()
    u = i / max(1, args.count - 1)
    ob.color = (0.15 + 0.8 * u, 0.35 * (1 - abs(2 * u - 1)) + 0.2, 0.95 - 0.8 * u, 1.0)
    snaps.append(ob)
skin.hide_render = True
arm.hide_render = True
# Orthographic camera framing every snapshot.
pts = [ob.matrix_world @ Vector(c) for ob in snaps for c in ob.bound_box]
lo = Vector((min(p[i] for p in pts) for i in range(3)))
hi = Vector((max(p[i] for p in pts) for i in range(3)))
centre = (lo + hi) / 2
cam_data = bpy.data.cameras.new("cam")
cam_data.type = "ORTHO"
extent_along = max(abs((p - centre).to_2d().dot(along)) for p in pts) * 2
extent_up = hi.z - lo.z
aspect = args.width / args.height
cam_data.ortho_scale = 1.1 * max(extent_along, extent_up * aspect)
cam = bpy.data.objects.new("cam", cam_data)
scene.collection.objects.link(cam)
dist = 10 * rig_h + (hi - lo).length
cam.location = centre + side.to_3d() * dist
cam.rotation_euler = (-side.to_3d()).to_track_quat("-Z", "Y").to_euler()
cam_data.clip_end = 4 * dist
scene.camera = cam
r = scene.render
r.engine = "BLENDER_WORKBENCH"
r.resolution_x, r.resolution_y, r.resolution_percentage = args.width, args.height, 100
r.film_transparent = False
shading = scene.display.shading
shading.light = "STUDIO"
shading.color_type = "OBJECT"
shading.show_shadows = False
scene.world = scene.world or bpy.data.worlds.new("world")
scene.world.color = (1.0, 1.0, 1.0)
r.filepath = args.out
r.image_settings.file_format = "PNG"
r.image_settings.color_mode = "RGB"  # no alpha: the background is opaque
r.image_settings.color_depth = "8"
r.image_settings.compression = 100
bpy.ops.render.render(write_still=True)
print("rendered %s: action %r, frames %s" % (args.out, action.name, frames))
