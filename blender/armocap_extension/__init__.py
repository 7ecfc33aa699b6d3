"""armocap for Blender: File > Import > ARKit take (armocap).

Imports a take (.take.json, .take.jsonl, .take.bin, .tmocap) or a BVH as armocap
converts and cleans it (the options of ``armocap convert`` and ``clean`` in the file
browser's side panel), as an armature with one action; shows the take's summary in the
armature's Object properties, with a button that writes and opens the quality report.
Retargets the take onto your own character (the active armature) through a bone map
found by name and correctable in a list, saved with the .blend and exportable as an
armocap rig file.
Errors are Blender reports of one line; the scene is left as it was.
"""

from __future__ import annotations

import json
import os
import tempfile

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from armocap.choices import CHOICE_TEXT, MAX_FPS
from armocap.io.formats import MOTION_READERS, TAKE_READERS

from . import importer, retarget


def _items(kind: str) -> list[tuple[str, str, str]]:
    """An EnumProperty's items from armocap's one list of the choices and their text."""
    return [(key, label, text) for key, (label, text) in CHOICE_TEXT[kind].items()]


_CLEAN, _ROOT, _FLOOR, _JOINTS, _EXTREMITIES = (_items(k) for k in ("clean", "root", "floor", "joints", "extremities"))
# the file browser's filter: every ending armocap reads a take or a motion from
_GLOB = ";".join(f"*{ending}" for ending in (*TAKE_READERS, *MOTION_READERS))


def _one_line(e: Exception) -> str:
    """An error as one report line, never a traceback: armocap's errors name the file
    and the place; anything else its type and message."""
    from armocap.errors import ArmocapError

    text = str(e) if isinstance(e, ArmocapError) else f"{type(e).__name__}: {e}"
    return " ".join(text.split())


class ARMOCAP_OT_import_take(bpy.types.Operator, ImportHelper):
    """Import an ARKit take or a BVH through armocap (converted and cleaned)"""

    bl_idname = "import_anim.armocap_take"
    bl_label = "Import ARKit take"
    bl_options = {"REGISTER", "UNDO", "PRESET"}

    filter_glob: StringProperty(default=_GLOB, options={"HIDDEN"})
    clean: EnumProperty(name="Clean", items=_CLEAN, default="offline")
    root: EnumProperty(name="Root", items=_ROOT, default="start")
    floor: EnumProperty(name="Floor", items=_FLOOR, default="auto")
    joints: EnumProperty(name="Joints", items=_JOINTS, default="body")
    fps: FloatProperty(name="Frame rate", default=0.0, min=0.0, max=MAX_FPS, description="0: the take's own rate")
    freeze_untracked: BoolProperty(
        name="Freeze untracked", default=False, description="Joints that never move as zero rotation"
    )
    extremities: EnumProperty(name="Extremities", items=_EXTREMITIES, default="auto")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        for name in ("clean", "root", "floor", "joints", "fps", "freeze_untracked", "extremities"):
            layout.prop(self, name)

    def settings(self) -> importer.ImportSettings:
        return importer.ImportSettings(
            self.clean, self.root, self.floor, self.joints, self.fps, self.freeze_untracked, self.extremities
        )

    def execute(self, context):
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            motion, summary = importer.make_motion(
                self.filepath, self.settings(), lambda f: wm.progress_update(int(100 * f))
            )
            name = os.path.basename(self.filepath).split(".")[0] or "take"
            arm = importer.add_armature(context, motion, name, lambda f: wm.progress_update(int(100 * f)))
            importer.remember(arm, self.filepath, self.settings(), summary)
            camera, video_warning = importer.add_reference_video(context, self.filepath, self.settings(), motion)
        except Exception as e:
            self.report({"ERROR"}, _one_line(e))
            return {"CANCELLED"}
        finally:
            wm.progress_end()
        for w in summary.get("warnings", [])[:3]:
            self.report({"WARNING"}, w)
        if camera is not None:
            self.report({"INFO"}, f"{camera.name}: the take's video behind the phone's camera")
        if video_warning:
            self.report({"WARNING"}, video_warning)
        self.report({"INFO"}, f"{arm.name}: {motion.n_frames} frames at {motion.fps:g} fps")
        return {"FINISHED"}


class ARMOCAP_OT_write_report(bpy.types.Operator):
    """Write the HTML quality report of this take and open it"""

    bl_idname = "armocap.write_report"
    bl_label = "Write quality report"

    @classmethod
    def poll(cls, context):
        return context.object is not None and "armocap_source" in context.object

    def execute(self, context):
        folder = bpy.path.abspath("//") if bpy.data.filepath else tempfile.gettempdir()
        try:
            path = importer.write_report(context.object, folder)
        except Exception as e:
            self.report({"ERROR"}, _one_line(e))
            return {"CANCELLED"}
        bpy.ops.wm.url_open(url="file://" + path)
        self.report({"INFO"}, f"report: {path}")
        return {"FINISHED"}


class ARMOCAP_PT_take(bpy.types.Panel):
    """The take's summary in the armature's Object properties."""

    bl_label = "ARKit take (armocap)"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        return context.object is not None and "armocap_summary" in context.object

    def draw(self, context):
        col = self.layout.column(align=True)
        for line in importer.summary_lines(context.object):
            col.label(text=line)
        self.layout.operator(ARMOCAP_OT_write_report.bl_idname, icon="TEXT")


class ArmocapBoneMapItem(bpy.types.PropertyGroup):
    """One bone of the user's character and the ARKit joint it follows ('' for none)."""

    bone: StringProperty(name="Bone")
    source: StringProperty(name="ARKit joint", description="The ARKit joint this bone follows; empty: none")


class ARMOCAP_UL_bone_map(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        row = layout.row(align=True)
        row.label(text=item.bone, icon="BONE_DATA")
        row.prop(item, "source", text="")


def _take_armature(context):
    """The selected armature that holds an armocap take (not the active one)."""
    return next((o for o in context.selected_objects if o is not context.object and "armocap_source" in o), None)


class ARMOCAP_OT_guess_map(bpy.types.Operator):
    """Map the active armature's bones to ARKit's joints by their names"""

    bl_idname = "armocap.guess_map"
    bl_label = "Map bones by name"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.object is not None and context.object.type == "ARMATURE"

    def execute(self, context):
        n = retarget.fill_map(context.object)
        self.report({"INFO"}, f"{n} of {len(context.object.armocap_map)} bones mapped")
        return {"FINISHED"}


class ARMOCAP_OT_export_rig(bpy.types.Operator, ExportHelper):
    """Write the active armature and its bone map as an armocap rig file (armocap --rig FILE)"""

    bl_idname = "armocap.export_rig"
    bl_label = "Export rig file"
    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        return context.object is not None and len(getattr(context.object, "armocap_map", [])) > 0

    def execute(self, context):
        try:
            retarget.export_rig(context.object, self.filepath)
        except Exception as e:
            self.report({"ERROR"}, _one_line(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"rig: {self.filepath}")
        return {"FINISHED"}


class ARMOCAP_OT_retarget(bpy.types.Operator):
    """Bake the selected take onto the active armature (your character) through its bone map"""

    bl_idname = "armocap.retarget"
    bl_label = "Retarget the take onto this character"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.object is not None and context.object.type == "ARMATURE" and _take_armature(context)

    def execute(self, context):
        target, take = context.object, _take_armature(context)
        try:
            if not len(target.armocap_map):
                retarget.fill_map(target)
            s = importer.ImportSettings(**json.loads(take["armocap_settings"]))
            motion, _ = importer.make_motion(take["armocap_source"], s)
            action = retarget.bake(motion, target, f"{take.name} on {target.name}")
        except Exception as e:
            self.report({"ERROR"}, _one_line(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"{action.name}: {motion.n_frames} frames")
        return {"FINISHED"}


class ARMOCAP_PT_retarget(bpy.types.Panel):
    """The character's bone map and the retarget button, in its Object properties."""

    bl_label = "ARKit retarget (armocap)"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        obj = context.object
        return obj is not None and obj.type == "ARMATURE" and "armocap_source" not in obj

    def draw(self, context):
        obj = context.object
        layout = self.layout
        layout.label(text="Select the imported take, then this character (active).")
        row = layout.row(align=True)
        row.operator(ARMOCAP_OT_guess_map.bl_idname, icon="FILE_REFRESH")
        row.operator(ARMOCAP_OT_export_rig.bl_idname, icon="EXPORT")
        layout.template_list("ARMOCAP_UL_bone_map", "", obj, "armocap_map", obj, "armocap_map_index", rows=8)
        layout.operator(ARMOCAP_OT_retarget.bl_idname, icon="ARMATURE_DATA")


def _menu(self, context):
    self.layout.operator(ARMOCAP_OT_import_take.bl_idname, text="ARKit take (armocap)")


_CLASSES = (
    ArmocapBoneMapItem,
    ARMOCAP_UL_bone_map,
    ARMOCAP_OT_import_take,
    ARMOCAP_OT_write_report,
    ARMOCAP_OT_guess_map,
    ARMOCAP_OT_export_rig,
    ARMOCAP_OT_retarget,
    ARMOCAP_PT_take,
    ARMOCAP_PT_retarget,
)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    # the bone map lives on the character's object: saved with the .blend
    bpy.types.Object.armocap_map = CollectionProperty(type=ArmocapBoneMapItem)
    bpy.types.Object.armocap_map_index = IntProperty()
    bpy.types.TOPBAR_MT_file_import.append(_menu)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(_menu)
    del bpy.types.Object.armocap_map_index
    del bpy.types.Object.armocap_map
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
