"""The choices and limits the command line offers and the library checks, in a module
that imports nothing heavy: ``armocap --help`` builds its options from these without
loading numpy (issue 12's start-up target)."""

ROOT_MODES = ("start", "world", "in-place")
CLEAN_PRESETS = ("offline", "live", "none")  # armocap clean: whole-take, causal, unchanged
LIVE_PRESETS = ("live", "none")  # armocap serve: no look-ahead beyond --delay-frames
RIG_PRESETS = ("arkit", "mixamo", "unity-humanoid", "ue5-mannequin", "smpl")  # rigs/presets/*.json, and ARKit's own
FLOOR_MODES = ("auto", "none")
# BVH units: metres per file unit (files carry no unit; CMU's is its own, 0.056444 m)
BVH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "cmu": 0.056444}
JOINT_SETS = ("body", "all")
# --extremities: solve the joints ARKit freezes only when the take has camera evidence
# (auto), also the feet of takes without (on), or never (off)
EXTREMITY_MODES = ("auto", "on", "off")
# retarget-reference --fingers: made-up finger motion (lab/fingers.py; the lab's clips
# have no fingers) or the neutral, straight fingers; and the default seed of the former
FINGER_MODES = ("procedural", "none")
FINGER_SEED = 0
# BVH channel orders: intrinsic, as the channel letters read (euler.py)
ROTATION_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
# Frame rates a take or a motion may claim or be resampled to: ARKit gives 60, BVH files
# from optical systems up to 480; beyond this a rate is a damaged number, and it would
# size the resampled grid. Checked in takes, BVH Frame Time and --fps.
MAX_FPS = 1000.0
MAX_SAMPLE_SECONDS = 4 * 3600.0  # `armocap sample --seconds`: four hours, 864,000 frames at 60 fps
# ARKit's body-anchor rate (frames per second): the default of every take and stream
# that does not say its own (arkit/FACTS: 975 samples in 16.25 s; Apple's exporter
# writes Frame Time 1/60)
ARKIT_FPS = 60.0
# `armocap serve`'s port (the phone and the monitor page) and VMC receivers' port
# (the "Marionette" side: VSeeFace, Warudo, EVMC4U listen there by default)
SERVE_PORT = 7798
VMC_PORT = 39539

# What each mode is, for the interfaces that show a label and a line per choice (the
# Blender extension's import panel); the keys are the choices above, in their order.
CHOICE_TEXT = {
    "clean": {
        "offline": (
            "Offline",
            "Whole-take cleaning: glitches rejected, gaps filled, zero-phase smoothing, feet planted",
        ),
        "live": ("Live", "Frame by frame, causal: as armocap serve cleans"),
        "none": ("None", "As converted, not cleaned"),
    },
    "root": {
        "start": ("Start", "Horizontal position and heading relative to the first tracked frame"),
        "world": ("World", "The anchor as ARKit captured it (the phone at the origin)"),
        "in-place": ("In place", "As start, without horizontal travel"),
    },
    "floor": {"auto": ("Auto", "The lowest foot at height 0"), "none": ("None", "ARKit's heights")},
    "joints": {
        "body": ("Body", "The joints ARKit solves and what reaches them"),
        "all": ("All", "All 91 joints"),
    },
    "extremities": {
        "auto": ("Auto", "The solvers measured to help, for takes with camera observations"),
        "on": ("On", "Every solver: wrists, fingers, head, and the feet also of takes without observations"),
        "off": ("Off", "As ARKit froze them"),
    },
}
