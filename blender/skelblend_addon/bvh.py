# Reading the CLI's output BVH and applying it to an existing armature as a new action. The BVH joints
# are the armature's bones (the CLI writes the full source rig, which the add-on exported from this
# armature), so each joint's local rotation becomes the pose bone's rotation relative to its rest
# matrix, as Blender's own BVH importer does it, and no second armature is made.
# Checked by tests/blender/test_addon.py (a round trip of an exported action, and a blend).
import math

AXES = {"X": 0, "Y": 1, "Z": 2}


class BvhError(Exception):
    pass


class Joint:
    __slots__ = ("name", "parent", "offset", "channels", "first_channel")

    def __init__(self, name, parent):
        self.name = name
        self.parent = parent
        self.offset = (0.0, 0.0, 0.0)
        self.channels = []
        self.first_channel = 0


class Bvh:
    """Joints (in file order), frame time and frames (lists of floats, one per channel)."""

    def __init__(self, joints, frame_time, frames):
        self.joints = joints
        self.frame_time = frame_time
        self.frames = frames

    @property
    def fps(self):
        return 1.0 / self.frame_time if self.frame_time > 0 else 30.0


def parse(path):
    with open(path, "r", encoding="utf-8", errors="replace") as f:
        tokens_by_line = [(i + 1, line.split()) for i, line in enumerate(f)]
    joints, stack, n_channels = [], [], 0
    pending = None  # the joint whose '{' comes next
    in_end_site = 0
    lines = iter(tokens_by_line)

    def fail(lineno, what):
        raise BvhError("%s: line %d: %s" % (path, lineno, what))

    for lineno, tok in lines:
        if not tok:
            continue
        key = tok[0].upper()
        if key == "HIERARCHY":
            continue
        if key in ("ROOT", "JOINT"):
            if len(tok) < 2:
                fail(lineno, "%s without a name" % tok[0])
            pending = Joint(" ".join(tok[1:]), stack[-1] if stack else None)
            joints.append(pending)
        elif key == "END":
            in_end_site = 1
            pending = None
        elif key == "{":
            if in_end_site == 1:
                in_end_site = 2
            elif pending is not None:
                stack.append(pending)
                pending = None
            else:
                fail(lineno, "'{' without a joint")
        elif key == "}":
            if in_end_site == 2:
                in_end_site = 0
            elif stack:
                stack.pop()
            else:
                fail(lineno, "unbalanced '}'")
        elif key == "OFFSET":
            if in_end_site:
                continue
            if not stack or len(tok) < 4:
                fail(lineno, "bad OFFSET")
            stack[-1].offset = tuple(float(v) for v in tok[1:4])
        elif key == "CHANNELS":
            if not stack:
                fail(lineno, "CHANNELS outside a joint")
            n = int(tok[1])
            stack[-1].channels = [c.lower() for c in tok[2:2 + n]]
            stack[-1].first_channel = n_channels
            n_channels += n
        elif key == "MOTION":
            break
        else:
            fail(lineno, "unexpected %r" % tok[0])
    frames, frame_time, count = [], None, None
    for lineno, tok in lines:
        if not tok:
            continue
        if tok[0].lower() == "frames:":
            count = int(tok[1])
        elif tok[0].lower() == "frame" and len(tok) >= 3:
            frame_time = float(tok[2])
        else:
            if len(tok) != n_channels:
                fail(lineno, "%d values, expected %d" % (len(tok), n_channels))
            frames.append([float(v) for v in tok])
    if not joints:
        raise BvhError("%s: no joints" % path)
    if count is not None and count != len(frames):
        raise BvhError("%s: the header says %d frames, the file has %d" % (path, count, len(frames)))
    return Bvh(joints, frame_time or 1.0 / 30.0, frames)


def joint_transform(joint, values):
    """(rotation as (order, (x, y, z)) radians or None, position or None) of one joint in one frame."""
    rot, pos, order = [0.0, 0.0, 0.0], None, ""
    for i, ch in enumerate(joint.channels):
        v = values[joint.first_channel + i]
        axis = AXES.get(ch[0].upper())
        if axis is None:
            continue
        if ch.endswith("rotation"):
            rot[axis] = math.radians(v)
            order += ch[0].upper()
        elif ch.endswith("position"):
            if pos is None:
                pos = list(joint.offset)
            pos[axis] = v
    return (order, rot) if order else None, pos


def apply_to_armature(obj, bvh, action_name, frame_start, scene_fps, replace_existing=True):
    """Writes `bvh` onto armature object `obj` as action `action_name` (made active). Keys are placed at
    frame_start + i * scene_fps / bvh_fps. Returns (action, bones without a joint, joints without a bone)."""
    import bpy
    from mathutils import Euler, Matrix, Vector

    bones = obj.data.bones
    action = bpy.data.actions.get(action_name)
    if action is not None and replace_existing and action.get("skelblend"):
        for fc in list(action.fcurves):
            action.fcurves.remove(fc)
    else:
        action = bpy.data.actions.new(action_name)
    action["skelblend"] = True
    step = scene_fps / bvh.fps
    times = [frame_start + i * step for i in range(len(bvh.frames))]
    unmatched = [j.name for j in bvh.joints if j.name not in bones]
    matched = {j.name for j in bvh.joints} & set(bones.keys())
    missing = [b.name for b in bones if b.name not in matched]
    for joint in bvh.joints:
        bone = bones.get(joint.name)
        if bone is None:
            continue
        pbone = obj.pose.bones[joint.name]
        rest = bone.matrix_local.to_3x3()
        rest_inv = rest.inverted()
        mode = pbone.rotation_mode
        rots, locs = [], []
        prev_e, prev_q = None, None
        for values in bvh.frames:
            r, p = joint_transform(joint, values)
            if r is not None:
                order, xyz = r
                # BVH's channel order "Z Y X" is R = Rz Ry Rx: mathutils names it by the reversed order.
                if len(order) == 3:
                    rm = Euler(xyz, order[::-1]).to_matrix()
                else:  # one or two rotation channels: the product in channel order
                    rm = Matrix.Identity(3)
                    for a in order:
                        rm = rm @ Matrix.Rotation(xyz[AXES[a]], 3, a)
                m = rest_inv @ rm @ rest
                if mode == "QUATERNION":
                    q = m.to_quaternion()
                    if prev_q is not None and q.dot(prev_q) < 0:
                        q.negate()
                    prev_q = q
                    rots.append(tuple(q))
                elif mode == "AXIS_ANGLE":
                    axis, angle = m.to_quaternion().to_axis_angle()
                    rots.append((angle, axis.x, axis.y, axis.z))
                else:
                    e = m.to_euler(mode, prev_e) if prev_e is not None else m.to_euler(mode)
                    prev_e = e
                    rots.append(tuple(e))
            if p is not None and not (bone.use_connect and bone.parent):
                # The position channel against the joint's offset, in the bone's rest frame.
                locs.append(tuple(rest_inv @ (Vector(p) - Vector(joint.offset))))
        group = joint.name
        if rots:
            path = {"QUATERNION": "rotation_quaternion",
                    "AXIS_ANGLE": "rotation_axis_angle"}.get(mode, "rotation_euler")
            _write_curves(action, 'pose.bones["%s"].%s' % (_escape(joint.name), path), rots, times, group)
        if locs:
            _write_curves(action, 'pose.bones["%s"].location' % _escape(joint.name), locs, times, group)
    if obj.animation_data is None:
        obj.animation_data_create()
    obj.animation_data.action = action
    return action, missing, unmatched


def _escape(name):
    return name.replace("\\", "\\\\").replace('"', '\\"')


def _write_curves(action, data_path, rows, times, group):
    for axis in range(len(rows[0])):
        fc = action.fcurves.new(data_path=data_path, index=axis, action_group=group)
        fc.keyframe_points.add(len(rows))
        co = [0.0] * (2 * len(rows))
        co[0::2] = times
        co[1::2] = [r[axis] for r in rows]
        fc.keyframe_points.foreach_set("co", co)
        for kp in fc.keyframe_points:
            kp.interpolation = "LINEAR"
        fc.update()
