# The add-on's operators. Train exports each chosen action as BVH and runs `skelblend train` in the
# background (a modal timer reads its progress into the status bar; Esc or Cancel sends SIGTERM, and the
# CLI saves a resumable model and exits). Blend, Generate and Reconstruct run the CLI the same way and
# apply its BVH to the same armature as a new action. In background mode (blender -b, the tests) each
# operator waits for its command instead. CLI failures are reported as errors with the CLI's message.
import json
import os
import re
import shlex
import shutil
import sys
import tempfile

import bpy

from . import bvh, cli, prefs, props

# One skelblend process at a time (the panel's Cancel button reaches it through here).
_running = {"job": None}


def running_job():
    return _running["job"]


def _armature(context):
    ob = context.active_object
    if ob is None or ob.type != "ARMATURE":
        raise cli.CliError("select an armature first (the active object is %s)" %
                           ("none" if ob is None else "a " + ob.type.lower()))
    return ob


def _scene_fps(scene):
    return scene.render.fps / scene.render.fps_base


def _up_axis(ob):
    """The exported BVH is in armature space: which of its axes is the world's up (the CLI takes y or z)."""
    from mathutils import Vector

    up = ob.matrix_world.to_3x3().inverted() @ Vector((0.0, 0.0, 1.0))
    return "z" if abs(up.z) >= abs(up.y) else "y"


def default_model_path(ob):
    """Next to the saved .blend (NAME_ARMATURE.skb), else in the temp dir."""
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", ob.name) or "armature"
    if bpy.data.filepath:
        d = os.path.dirname(bpy.data.filepath)
        stem = os.path.splitext(os.path.basename(bpy.data.filepath))[0]
        return os.path.join(d, "%s_%s.skb" % (stem, safe))
    d = os.path.join(tempfile.gettempdir(), "skelblend")
    os.makedirs(d, exist_ok=True)
    return os.path.join(d, "%s.skb" % safe)


def _ensure_bvh_exporter():
    if "io_anim_bvh" not in bpy.context.preferences.addons:
        import addon_utils

        addon_utils.enable("io_anim_bvh", default_set=True)


def export_action(context, ob, action, path):
    """Writes `action` on armature `ob` to `path` with Blender's BVH exporter, over the action's frame range."""
    _ensure_bvh_exporter()
    ad = ob.animation_data or ob.animation_data_create()
    saved = (ad.action, ad.use_nla)
    start, end = action.frame_range
    try:
        ad.action = action
        ad.use_nla = False  # only this action moves the bones while exporting
        with context.temp_override(object=ob, active_object=ob, selected_objects=[ob],
                                   selected_editable_objects=[ob]):
            res = bpy.ops.export_anim.bvh(filepath=path, check_existing=False, frame_start=int(round(start)),
                                          frame_end=int(round(end)), rotate_mode="NATIVE", global_scale=1.0)
    finally:
        ad.action, ad.use_nla = saved
    if "FINISHED" not in res or not os.path.isfile(path):
        raise cli.CliError("exporting action %r as BVH failed" % action.name)
    return int(round(end)) - int(round(start)) + 1


def _popup(context, title, text):
    if bpy.app.background or context.window_manager is None or not context.window_manager.windows:
        return

    def draw(menu, _ctx):
        for line in text.split(" | "):
            menu.layout.label(text=line[:200])

    context.window_manager.popup_menu(draw, title=title, icon="ERROR")


class _CliOperator:
    """Runs one CLI command: modal with a timer in the UI, waiting in background mode."""

    blocking: bpy.props.BoolProperty(name="Wait", default=False, options={"SKIP_SAVE", "HIDDEN"},
                                     description="Wait for the command instead of running it in the background")

    label = "command"

    def prepare(self, context):
        """Returns the argv to run (may raise cli.CliError)."""
        raise NotImplementedError

    def succeeded(self, context, job):
        """After exit code 0: apply the result; returns the message for the report."""
        raise NotImplementedError

    def cleanup(self):
        tmp = getattr(self, "_tmp", None)
        if tmp and os.path.isdir(tmp):
            shutil.rmtree(tmp, ignore_errors=True)

    def _fail(self, context, message):
        self.report({"ERROR"}, message)
        _popup(context, "skelblend " + self.label, message)
        print("skelblend add-on: error: " + message, file=sys.stderr)

    def execute(self, context):
        if running_job() is not None:
            self.report({"ERROR"}, "skelblend is already running (%s); cancel it or wait" % running_job().label)
            return {"CANCELLED"}
        self._tmp = None
        try:
            argv = self.prepare(context)
            exe = prefs.executable(context)
            job = cli.Job([exe] + argv, self.label)
        except (cli.CliError, bvh.BvhError, OSError) as e:
            self.cleanup()
            self._fail(context, str(e))
            return {"CANCELLED"}
        self._job = job
        _running["job"] = job
        print("skelblend add-on: running " + " ".join(shlex.quote(a) for a in job.argv))
        if self.blocking or bpy.app.background:
            last = [None]

            def show(j):
                if (j.fraction, j.status) != last[0]:
                    last[0] = (j.fraction, j.status)
                    print(j.status_text())

            try:
                job.wait(on_progress=show)
            except KeyboardInterrupt:
                job.cancel()
                job.wait()
            return self._finish(context)
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.25, window=context.window)
        wm.modal_handler_add(self)
        wm.skelblend_progress = 0.0
        wm.skelblend_status = "starting skelblend " + self.label
        context.workspace.status_text_set(wm.skelblend_status)
        return {"RUNNING_MODAL"}

    def invoke(self, context, event):
        return self.execute(context)

    def modal(self, context, event):
        job = self._job
        if event.type == "ESC" and event.value == "PRESS":
            job.cancel()
            context.window_manager.skelblend_status = "cancelling: the CLI stops after the current iteration"
            return {"RUNNING_MODAL"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        done = job.poll()
        wm = context.window_manager
        wm.skelblend_progress = 100.0 * job.fraction
        if not job.cancelled:
            wm.skelblend_status = job.status_text()
        context.workspace.status_text_set(wm.skelblend_status)
        for area in context.screen.areas if context.screen else ():
            if area.type in ("VIEW_3D", "PROPERTIES"):
                area.tag_redraw()
        if not done:
            return {"PASS_THROUGH"}
        wm.event_timer_remove(self._timer)
        context.workspace.status_text_set(None)
        wm.skelblend_status = ""
        wm.skelblend_progress = 0.0
        return self._finish(context)

    def cancel(self, context):
        # Blender ends the modal operator (a new file is loaded, Blender quits): stop the CLI too, which
        # for training still saves its model.
        job = self._job
        job.cancel()
        try:
            job.wait(timeout=60)
        except cli.CliError:
            job.kill()
        _running["job"] = None
        context.workspace.status_text_set(None)
        self.cleanup()

    def _finish(self, context):
        job = self._job
        _running["job"] = None
        try:
            if job.returncode == 0:
                try:
                    msg = self.succeeded(context, job)
                except (cli.CliError, bvh.BvhError, OSError) as e:
                    self._fail(context, str(e))
                    return {"CANCELLED"}
                self.report({"INFO"}, msg)
                print("skelblend add-on: " + msg)
                return {"FINISHED"}
            if job.cancelled:
                msg = self.cancelled_message(job)
                self.report({"WARNING"}, msg)
                print("skelblend add-on: " + msg)
                return {"CANCELLED"}
            self._fail(context, job.error_message())
            return {"CANCELLED"}
        finally:
            self.cleanup()

    def cancelled_message(self, job):
        return "skelblend %s cancelled (exit code %s)" % (self.label, job.returncode)


class SKELBLEND_OT_train(_CliOperator, bpy.types.Operator):
    """Export the chosen actions as BVH and train a skelblend model on them in the background"""

    bl_idname = "skelblend.train"
    bl_label = "Train"
    label = "train"

    def prepare(self, context):
        ob = _armature(context)
        s = ob.skelblend
        actions = [c.action for c in s.clips if c.action is not None]
        if not actions:
            raise cli.CliError("add the actions to train on (at least one; two or more to blend)")
        if len({a.name for a in actions}) != len(actions):
            raise cli.CliError("an action is listed twice in the training list")
        self._tmp = tempfile.mkdtemp(prefix="skelblend_clips_")
        taken, clips = set(), []
        for a in actions:
            path = os.path.join(self._tmp, cli.sanitize_clip_name(a.name, taken) + ".bvh")
            export_action(context, ob, a, path)
            clips.append(path)
        self._model = default_model_path(ob)
        self._ob_name = ob.name
        self._actions = [a.name for a in actions]
        argv = ["train"] + clips + ["-o", self._model, "--force", "--preset", s.preset, "--seed", str(s.train_seed),
                                    "--up-axis", _up_axis(ob)]
        if s.iterations > 0:
            argv += ["--iters", str(s.iterations)]
        try:
            argv += shlex.split(s.extra_args)
        except ValueError as e:
            raise cli.CliError("extra options: %s" % e)
        return argv

    def succeeded(self, context, job):
        ob = bpy.data.objects[self._ob_name]
        ob.skelblend.model_path = self._model
        ob.skelblend.trained_actions = json.dumps(self._actions)
        return "trained %s on %d actions (%s)" % (self._model, len(self._actions), ", ".join(self._actions))

    def cancelled_message(self, job):
        # The CLI saved what it had (exit 128 + signal); train again to start over.
        return "training cancelled (exit code %s); the partial model is in %s" % (job.returncode, self._model)


def _model_and_names(ob):
    s = ob.skelblend
    model = bpy.path.abspath(s.model_path)
    if not s.model_path:
        raise cli.CliError("no model yet: train one first")
    if not os.path.isfile(model):
        raise cli.CliError("the model file %s does not exist: train again" % model)
    return model, props.trained_names(s)


def _motion_index(names, action, what):
    if action is None:
        raise cli.CliError("%s: choose a trained action" % what)
    if action.name not in names:
        raise cli.CliError("%s: action %r is not one the model was trained on (%s)" %
                           (what, action.name, ", ".join(names)))
    return names.index(action.name)


class _ApplyOperator(_CliOperator):
    """Commands whose output BVH becomes a new action on the armature."""

    def out_path(self, name):
        self._tmp = self._tmp or tempfile.mkdtemp(prefix="skelblend_out_")
        return os.path.join(self._tmp, name)

    def apply(self, context, path, action_name):
        ob = bpy.data.objects[self._ob_name]
        data = bvh.parse(path)
        start = ob.skelblend.frame_start
        action, missing, unmatched = bvh.apply_to_armature(ob, data, action_name, start, _scene_fps(context.scene))
        if unmatched:
            self.report({"WARNING"}, "joints with no bone of that name, skipped: " + ", ".join(unmatched[:10]))
        if missing:
            self.report({"WARNING"}, "bones the result does not move: " + ", ".join(missing[:10]))
        return action, len(data.frames)


class SKELBLEND_OT_blend(_ApplyOperator, bpy.types.Operator):
    """Blend the trained actions along the map and add the result as a new action on this armature"""

    bl_idname = "skelblend.blend"
    bl_label = "Blend"
    label = "blend"

    def prepare(self, context):
        ob = _armature(context)
        s = ob.skelblend
        model, names = _model_and_names(ob)
        if not s.map_name.strip():
            raise cli.CliError("give the map a name (the new action is named after it)")
        segs = []
        for i, seg in enumerate(s.segments):
            segs.append((_motion_index(names, seg.action, "segment %d" % (i + 1)), seg.seconds, seg.transition,
                         seg.transition_seconds))
        self._map = cli.build_map(segs)
        self._ob_name = ob.name
        self._tmp = None
        self._out = self.out_path("blend.bvh")
        argv = ["blend", model, "--map", self._map, "-o", self._out, "--seed", str(s.blend_seed), "--force"]
        if not s.foot_fix:
            argv.append("--no-foot-fix")
        return argv

    def succeeded(self, context, job):
        ob = bpy.data.objects[self._ob_name]
        action, n = self.apply(context, self._out, ob.skelblend.map_name.strip())
        action["skelblend_map"] = self._map
        return "blend %s: %d frames as action %r" % (self._map, n, action.name)


class SKELBLEND_OT_generate(_ApplyOperator, bpy.types.Operator):
    """New variations of one trained action, each added as a new action on this armature"""

    bl_idname = "skelblend.generate"
    bl_label = "Generate"
    label = "generate"

    def prepare(self, context):
        ob = _armature(context)
        s = ob.skelblend
        model, names = _model_and_names(ob)
        k = _motion_index(names, s.motion, "generate")
        self._ob_name, self._tmp, self._name = ob.name, None, s.motion.name
        self._count, self._seed = s.gen_count, s.gen_seed
        self._out = self.out_path("var.bvh")
        argv = ["generate", model, "--motion", str(k), "-o", self._out, "--seed", str(s.gen_seed), "--count",
                str(s.gen_count), "--force"]
        if s.gen_seconds > 0:
            argv += ["--seconds", cli.seconds_token(s.gen_seconds)[:-1]]
        if not s.foot_fix:
            argv.append("--no-foot-fix")
        return argv

    def succeeded(self, context, job):
        made = []
        for i in range(self._count):
            path = self._out if self._count == 1 else self.out_path("var_%03d.bvh" % i)
            action, n = self.apply(context, path, "%s_var%d" % (self._name, self._seed + i))
            made.append(action.name)
        return "generated %s" % ", ".join(made)


class SKELBLEND_OT_reconstruct(_ApplyOperator, bpy.types.Operator):
    """The model's reconstruction of one trained action (a quality check), as a new action"""

    bl_idname = "skelblend.reconstruct"
    bl_label = "Reconstruct"
    label = "reconstruct"

    def prepare(self, context):
        ob = _armature(context)
        s = ob.skelblend
        model, names = _model_and_names(ob)
        k = _motion_index(names, s.motion, "reconstruct")
        self._ob_name, self._tmp, self._name = ob.name, None, s.motion.name
        self._out = self.out_path("rec.bvh")
        argv = ["reconstruct", model, "--motion", str(k), "-o", self._out, "--force"]
        if not s.foot_fix:
            argv.append("--no-foot-fix")
        return argv

    def succeeded(self, context, job):
        action, n = self.apply(context, self._out, self._name + "_reconstructed")
        return "reconstructed %r: %d frames as action %r" % (self._name, n, action.name)


class SKELBLEND_OT_cancel(bpy.types.Operator):
    """Stop the running skelblend command (training saves a resumable model first)"""

    bl_idname = "skelblend.cancel"
    bl_label = "Cancel"

    @classmethod
    def poll(cls, context):
        return running_job() is not None

    def execute(self, context):
        running_job().cancel()
        context.window_manager.skelblend_status = "cancelling: the CLI stops after the current iteration"
        return {"FINISHED"}


def _actions_of(ob):
    """Actions whose curves animate this armature's bones."""
    bones = set(ob.data.bones.keys())
    out = []
    for a in bpy.data.actions:
        if a.get("skelblend"):
            continue  # the add-on's own results
        for fc in a.fcurves:
            m = re.match(r'pose\.bones\["(.*?)"\]', fc.data_path)
            if m and m.group(1) in bones:
                out.append(a)
                break
    return out


class SKELBLEND_OT_clip_add(bpy.types.Operator):
    """Add an action to the training list (the armature's current action, else an empty slot)"""

    bl_idname = "skelblend.clip_add"
    bl_label = "Add action"
    all_actions: bpy.props.BoolProperty(name="All", default=False,
                                        description="Add every action that animates this armature's bones")

    def execute(self, context):
        try:
            ob = _armature(context)
        except cli.CliError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        s = ob.skelblend
        have = {c.action for c in s.clips}
        if self.all_actions:
            new = [a for a in _actions_of(ob) if a not in have]
        else:
            cur = ob.animation_data.action if ob.animation_data else None
            new = [cur if cur is not None and cur not in have else None]
        for a in new:
            s.clips.add().action = a
        s.clip_index = len(s.clips) - 1
        return {"FINISHED"}


class SKELBLEND_OT_clip_remove(bpy.types.Operator):
    """Remove the selected action from the training list"""

    bl_idname = "skelblend.clip_remove"
    bl_label = "Remove action"

    def execute(self, context):
        s = context.active_object.skelblend
        if 0 <= s.clip_index < len(s.clips):
            s.clips.remove(s.clip_index)
            s.clip_index = min(s.clip_index, len(s.clips) - 1)
        return {"FINISHED"}


class SKELBLEND_OT_segment_add(bpy.types.Operator):
    """Add a segment to the map (the next trained action, 2 s)"""

    bl_idname = "skelblend.segment_add"
    bl_label = "Add segment"

    def execute(self, context):
        s = context.active_object.skelblend
        names = props.trained_names(s)
        seg = s.segments.add()
        if names:
            seg.action = bpy.data.actions.get(names[(len(s.segments) - 1) % len(names)])
        s.segment_index = len(s.segments) - 1
        return {"FINISHED"}


class SKELBLEND_OT_segment_remove(bpy.types.Operator):
    """Remove the selected segment"""

    bl_idname = "skelblend.segment_remove"
    bl_label = "Remove segment"

    def execute(self, context):
        s = context.active_object.skelblend
        if 0 <= s.segment_index < len(s.segments):
            s.segments.remove(s.segment_index)
            s.segment_index = min(s.segment_index, len(s.segments) - 1)
        return {"FINISHED"}


class SKELBLEND_OT_segment_move(bpy.types.Operator):
    """Move the selected segment up or down"""

    bl_idname = "skelblend.segment_move"
    bl_label = "Move segment"
    direction: bpy.props.EnumProperty(items=(("UP", "Up", ""), ("DOWN", "Down", "")))

    def execute(self, context):
        s = context.active_object.skelblend
        i = s.segment_index
        j = i - 1 if self.direction == "UP" else i + 1
        if 0 <= i < len(s.segments) and 0 <= j < len(s.segments):
            s.segments.move(i, j)
            s.segment_index = j
        return {"FINISHED"}


_classes = (SKELBLEND_OT_train, SKELBLEND_OT_blend, SKELBLEND_OT_generate, SKELBLEND_OT_reconstruct,
            SKELBLEND_OT_cancel, SKELBLEND_OT_clip_add, SKELBLEND_OT_clip_remove, SKELBLEND_OT_segment_add,
            SKELBLEND_OT_segment_remove, SKELBLEND_OT_segment_move)


def register():
    for c in _classes:
        bpy.utils.register_class(c)


def unregister():
    job = running_job()
    if job is not None:
        job.cancel()
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
