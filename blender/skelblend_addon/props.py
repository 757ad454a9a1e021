# What the add-on keeps per armature object (Object.skelblend): the actions to train on, the model, the
# map's segments and the generate/reconstruct settings; and the running job's progress on the window
# manager (shown in the panel next to the status-bar text). Checked by tests/blender/test_addon.py.
import json

import bpy


def trained_names(settings):
    """The trained actions' names, in the model's motion order (index k is motion k)."""
    try:
        names = json.loads(settings.trained_actions or "[]")
    except ValueError:
        return []
    return names if isinstance(names, list) else []


def _poll_trained(self, action):
    # self is a segment or the settings; either way the owner is the armature object
    settings = self.id_data.skelblend
    return action.name in trained_names(settings)


class SkelblendClip(bpy.types.PropertyGroup):
    action: bpy.props.PointerProperty(name="Action", type=bpy.types.Action,
                                      description="An action of this armature to train on")


class SkelblendSegment(bpy.types.PropertyGroup):
    action: bpy.props.PointerProperty(name="Action", type=bpy.types.Action, poll=_poll_trained,
                                      description="The trained action this segment plays")
    seconds: bpy.props.FloatProperty(name="Duration", default=2.0, min=1.0 / 30.0, soft_max=60.0, unit="TIME_ABSOLUTE",
                                     description="Length of the segment (the model runs at 30 fps)")
    transition: bpy.props.EnumProperty(
        name="Transition",
        description="How this segment turns into the next one",
        items=(("SMOOTH", "Smooth", "Smoothstep weights 3u²-2u³ over the transition"),
               ("RAMP", "Ramp", "Linear weights over the transition"),
               ("CUT", "Cut", "Switch at once")),
        default="SMOOTH")
    transition_seconds: bpy.props.FloatProperty(name="Transition length", default=0.5, min=1.0 / 30.0, soft_max=10.0,
                                                unit="TIME_ABSOLUTE")


class SkelblendSettings(bpy.types.PropertyGroup):
    clips: bpy.props.CollectionProperty(type=SkelblendClip)
    clip_index: bpy.props.IntProperty(default=0)
    preset: bpy.props.EnumProperty(
        name="Preset",
        items=(("quick", "Quick", "300 iterations per stage group"),
               ("paper", "Paper", "15000 iterations per stage group"),
               ("ganimator", "GANimator", "the original GANimator settings")),
        default="quick")
    iterations: bpy.props.IntProperty(name="Iterations", default=0, min=0,
                                      description="Iterations per stage group; 0: the preset's")
    train_seed: bpy.props.IntProperty(name="Seed", default=1337, min=0)
    extra_args: bpy.props.StringProperty(
        name="Extra options",
        description="More `skelblend train` options, as on the command line (e.g. --set lambda_con=2)")
    model_path: bpy.props.StringProperty(name="Model", subtype="FILE_PATH",
                                         description="The trained model file (written by Train)")
    trained_actions: bpy.props.StringProperty(
        name="Trained actions", description="JSON list of the actions the model was trained on, in motion order")

    segments: bpy.props.CollectionProperty(type=SkelblendSegment)
    segment_index: bpy.props.IntProperty(default=0)
    map_name: bpy.props.StringProperty(name="Map name", default="blend",
                                       description="Name of the new action the blend becomes")
    blend_seed: bpy.props.IntProperty(name="Seed", default=0, min=0, description="Noise seed of the blend")
    foot_fix: bpy.props.BoolProperty(name="Foot fix", default=True,
                                     description="Pin feet where the motion says they touch the ground (CLI default)")
    frame_start: bpy.props.IntProperty(name="Start frame", default=1,
                                       description="Scene frame where new actions start")

    motion: bpy.props.PointerProperty(name="Action", type=bpy.types.Action, poll=_poll_trained,
                                      description="The trained action to vary or reconstruct")
    gen_seconds: bpy.props.FloatProperty(name="Duration", default=0.0, min=0.0, unit="TIME_ABSOLUTE",
                                         description="Length of each variation; 0: the clip's own length")
    gen_count: bpy.props.IntProperty(name="Count", default=1, min=1, max=100)
    gen_seed: bpy.props.IntProperty(name="Seed", default=0, min=0)


_classes = (SkelblendClip, SkelblendSegment, SkelblendSettings)


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.Object.skelblend = bpy.props.PointerProperty(type=SkelblendSettings)
    bpy.types.WindowManager.skelblend_progress = bpy.props.FloatProperty(
        name="Progress", subtype="PERCENTAGE", min=0, max=100, default=0)
    bpy.types.WindowManager.skelblend_status = bpy.props.StringProperty(name="Status", default="")


def unregister():
    del bpy.types.WindowManager.skelblend_status
    del bpy.types.WindowManager.skelblend_progress
    del bpy.types.Object.skelblend
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
