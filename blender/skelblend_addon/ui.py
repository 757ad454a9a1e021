# The add-on's panels in the 3D Viewport's sidebar (N > skelblend): Train (actions, preset, progress,
# cancel), Blend (the map's segments and transitions, seed) and Variations (generate, reconstruct).
# Checked by tests/blender/test_addon.py (drawn with a layout that checks every name they use).
import bpy

from . import ops, props


class SKELBLEND_UL_clips(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        layout.prop(item, "action", text="", icon="ACTION")


class SKELBLEND_UL_segments(bpy.types.UIList):
    # One line per segment: action, duration and the transition into the next; the selected segment is
    # edited below the list (editable fields in the row hide the action's name at the sidebar's default
    # width).
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        text = "%d  %s  %.3gs" % (index + 1, item.action.name if item.action else "(no action)", item.seconds)
        if index + 1 < len(data.segments):
            text += ", then cut" if item.transition == "CUT" else ", then %s %.3gs" % (item.transition.lower(),
                                                                                      item.transition_seconds)
        layout.label(text=text, icon="ACTION")


class _Panel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "skelblend"

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == "ARMATURE"


def _progress(layout, context):
    job = ops.running_job()
    if job is None:
        return
    wm = context.window_manager
    box = layout.box()
    box.label(text=wm.skelblend_status or job.status_text(), icon="TIME")
    row = box.row()
    row.enabled = False
    row.prop(wm, "skelblend_progress", slider=True, text="")
    box.operator("skelblend.cancel", icon="CANCEL")


class SKELBLEND_PT_train(_Panel, bpy.types.Panel):
    bl_label = "skelblend: Train"

    def draw(self, context):
        layout = self.layout
        s = context.active_object.skelblend
        layout.label(text="Actions to train on (motion 0, 1, ...):")
        row = layout.row()
        row.template_list("SKELBLEND_UL_clips", "", s, "clips", s, "clip_index", rows=3)
        col = row.column(align=True)
        col.operator("skelblend.clip_add", icon="ADD", text="")
        col.operator("skelblend.clip_remove", icon="REMOVE", text="")
        col.operator("skelblend.clip_add", icon="ACTION", text="").all_actions = True
        col = layout.column(align=True)
        col.prop(s, "preset")
        col.prop(s, "iterations")
        col.prop(s, "train_seed")
        col.prop(s, "extra_args")
        row = layout.row()
        row.enabled = ops.running_job() is None
        row.operator("skelblend.train", icon="PLAY")
        _progress(layout, context)
        layout.prop(s, "model_path")
        names = props.trained_names(s)
        if names:
            layout.label(text="Motions: " + ", ".join("%d %s" % kn for kn in enumerate(names)))


class SKELBLEND_PT_blend(_Panel, bpy.types.Panel):
    bl_label = "skelblend: Blend"

    def draw(self, context):
        layout = self.layout
        s = context.active_object.skelblend
        layout.label(text="Segments, in order:")
        row = layout.row()
        row.template_list("SKELBLEND_UL_segments", "", s, "segments", s, "segment_index", rows=3)
        col = row.column(align=True)
        col.operator("skelblend.segment_add", icon="ADD", text="")
        col.operator("skelblend.segment_remove", icon="REMOVE", text="")
        col.operator("skelblend.segment_move", icon="TRIA_UP", text="").direction = "UP"
        col.operator("skelblend.segment_move", icon="TRIA_DOWN", text="").direction = "DOWN"
        if 0 <= s.segment_index < len(s.segments):
            seg = s.segments[s.segment_index]
            box = layout.box()
            box.label(text="Segment %d" % (s.segment_index + 1))
            box.prop(seg, "action")
            box.prop(seg, "seconds")
            if s.segment_index + 1 < len(s.segments):
                row = box.row(align=True)
                row.prop(seg, "transition", text="Into %d" % (s.segment_index + 2))
                sub = row.row(align=True)
                sub.enabled = seg.transition != "CUT"
                sub.prop(seg, "transition_seconds", text="")
        col = layout.column(align=True)
        col.prop(s, "map_name")
        col.prop(s, "blend_seed")
        col.prop(s, "foot_fix")
        col.prop(s, "frame_start")
        row = layout.row()
        row.enabled = ops.running_job() is None and bool(s.model_path)
        row.operator("skelblend.blend", icon="NLA")


class SKELBLEND_PT_variations(_Panel, bpy.types.Panel):
    bl_label = "skelblend: Variations"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        s = context.active_object.skelblend
        col = layout.column(align=True)
        col.prop(s, "motion")
        col.prop(s, "gen_seconds")
        col.prop(s, "gen_count")
        col.prop(s, "gen_seed")
        row = layout.row(align=True)
        row.enabled = ops.running_job() is None and bool(s.model_path)
        row.operator("skelblend.generate", icon="SHADERFX")
        row.operator("skelblend.reconstruct", icon="FILE_REFRESH")


_classes = (SKELBLEND_UL_clips, SKELBLEND_UL_segments, SKELBLEND_PT_train, SKELBLEND_PT_blend, SKELBLEND_PT_variations)


def register():
    for c in _classes:
        bpy.utils.register_class(c)


def unregister():
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
