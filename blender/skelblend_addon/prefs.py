# The add-on's preferences: where the skelblend executable is (empty: $SKELBLEND_EXE, then PATH).
# Checked by tests/blender/test_addon.py, which points it at the binary under test.
import bpy

from . import cli


class SkelblendPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    executable: bpy.props.StringProperty(
        name="skelblend executable",
        description="Path of the skelblend program; empty: $%s, else skelblend on PATH" % cli.ENV_VAR,
        subtype="FILE_PATH",
        default="",
    )

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "executable")
        try:
            layout.label(text="Using: " + cli.find_executable(bpy.path.abspath(self.executable)), icon="CHECKMARK")
        except cli.CliError as e:
            layout.label(text=str(e), icon="ERROR")


def executable(context):
    addon = context.preferences.addons.get(__package__)
    configured = addon.preferences.executable if addon else ""
    return cli.find_executable(bpy.path.abspath(configured) if configured else "")


def register():
    bpy.utils.register_class(SkelblendPreferences)


def unregister():
    bpy.utils.unregister_class(SkelblendPreferences)
