"""The joints ARKit freezes, solved from other evidence: wrists and fingers from Vision's
hand points, the head and neck from the face's angles, ankles and toes from the floor
and the leg's motion. One stage, shared by convert, clean, serve and the Blender
extension; it does nothing to a take without observations (``enable="auto"``).

``solve_extremities`` works on a Motion in ARKit's world (the root as captured:
``ConvertOptions.as_captured``), where the camera's pose applies as recorded; the
callers place the root and the floor afterwards (``clean.pipeline.place_motion``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..choices import EXTREMITY_MODES
from ..clean.feet import FeetParams
from ..errors import ArmocapError
from ..motion import Motion
from ..progress import stage
from ..take import Take
from ..vision import drop_garbage
from .evidence import SOURCE_ARKIT, SOURCE_NAMES, moving_columns, observations_of

# The joint groups whose source is reported per frame (info["extremities"]["source"]).
GROUPS = (
    "left wrist", "right wrist", "left fingers", "right fingers", "head", "left foot", "right foot", "left arm",
    "right arm",
)  # fmt: skip
HAND_GROUPS = GROUPS[:4]  # what VMC's finger bones carry


# The solvers "auto" applies: only those the lab measured closer to the truth than the
# frozen joints they replace (`python bench/extremities.py`, 18 clips, tripod and
# hand-held, docs/extremities.md): the head (median 24.5 -> 5.3 deg). The wrists came
# out further from the truth than frozen (21.3 -> 33.2 deg median) and the ankles too
# (20.3 -> 22.7 tripod; 16.5 -> 18.0 against a truth whose flat foot is ARKit's, the
# feet section of docs/extremities.md): they run with "on" only, until they are.
AUTO_SOLVERS = frozenset({"head", "fingers"})
# The hand solver's three parts, each written only when asked for (the hand is fitted
# for any of them): "fingers" their curls, "wrists" the hand's rotation relative to the
# forearm, "arms" the upper arm and forearm turned so the wrist lands where the hand
# was seen.
HAND_SOLVERS = frozenset({"fingers", "wrists", "arms"})
ALL_SOLVERS = HAND_SOLVERS | {"head", "feet"}


def hand_options(run: frozenset[str]):
    """The hand solver's options (hands.HandOptions) for the solvers ``run``.

    >>> o = hand_options(frozenset({"head", "fingers"}))
    >>> o.fingers, o.wrists, o.arms
    (True, False, False)
    """
    from .hands import HandOptions

    return HandOptions(fingers="fingers" in run, wrists="wrists" in run, arms="arms" in run)


def solvers_for(mode: str) -> frozenset[str]:
    """The solvers a mode ("auto", "on", "off") runs.

    >>> sorted(solvers_for("auto")), sorted(solvers_for("on")), sorted(solvers_for("off"))
    (['fingers', 'head'], ['arms', 'feet', 'fingers', 'head', 'wrists'], [])
    """
    return {"auto": AUTO_SOLVERS, "on": ALL_SOLVERS}.get(mode, frozenset())


@dataclass
class ExtremityOptions:
    """enable: "auto" (when the take has camera observations, the solvers measured to
    help - AUTO_SOLVERS, the head; a take without them is left exactly as it is), "on"
    (every solver: wrists and fingers, head, and the feet, also of a take without camera
    evidence), "off". hands, head, feet: each solver's own switch, within what the mode
    runs; arms: the arms corrected from the hands seen (with the hands only).
    feet_params: the contact settings (the cleaning feet stage's)."""

    enable: str = "auto"
    hands: bool = True
    arms: bool = True
    head: bool = True
    feet: bool = True
    feet_params: FeetParams = field(default_factory=FeetParams)

    def check(self) -> None:
        if self.enable not in EXTREMITY_MODES:
            raise ArmocapError(f"--extremities must be one of {', '.join(EXTREMITY_MODES)}, not {self.enable!r}")
        self.feet_params.check()

    def solvers(self) -> frozenset[str]:
        """The solvers this mode runs with their switches on (``solvers_for`` narrowed)."""
        on = {
            "fingers": self.hands,
            "wrists": self.hands,
            "arms": self.hands and self.arms,
            "head": self.head,
            "feet": self.feet,
        }
        return frozenset(s for s in solvers_for(self.enable) if on[s])

    def wanted(self, take: Take) -> bool:
        """Whether the stage runs on ``take``: with "on", only when one of its switched-on
        solvers can (the feet on any take, the camera's solvers on observations), so a
        take it would leave alone keeps today's conversion, byte for byte."""
        seen = observations_of(take) is not None
        if self.enable == "on":
            return self.feet or (seen and (self.hands or self.head))
        return self.enable == "auto" and seen


def _hands_solver():
    """The hand helper's ``solve_hands``, or None while it is not there."""
    try:
        from .hands import solve_hands
    except ImportError:
        return None
    return solve_hands


def solve_extremities(motion: Motion, take: Take, options: ExtremityOptions | None = None) -> Motion:
    """The motion with its wrists, fingers, head, neck, ankles and toes solved.

    Args:
        motion: (F frames) made from ``take`` in ARKit's world (root as captured),
            world-aligned rest frames, metres.
        take: the capture; its ``vision`` (VisionObservations) is the camera evidence.
        options: see ExtremityOptions.

    Returns:
        ``motion`` itself when the stage does not run (byte-identical output);
        otherwise a new Motion whose ``info["extremities"]`` holds ``source`` (group
        -> (F,) int8 codes, evidence.SOURCE_*: where each group's rotation came from on
        each frame), ``source_names``, ``floor_m`` (the feet's floor, ARKit's world,
        when the feet were solved), ``dropped`` (garbage observations by reason) and
        ``report`` (what each solver did). Groups a solver did not touch stay ARKit's.
    """
    o = options or ExtremityOptions()
    o.check()
    if not o.wanted(take):
        return motion
    run = o.solvers()
    with_hands, with_head, with_feet = (bool(HAND_SOLVERS & run), "head" in run, "feet" in run)
    out = motion.replace(motion.rotations.copy())
    n = out.n_frames
    sources = {g: np.full(n, SOURCE_ARKIT, np.int8) for g in GROUPS}
    report: dict = {}
    info: dict = {"source": sources, "source_names": list(SOURCE_NAMES), "report": report, "dropped": {}}
    obs = observations_of(take)
    if obs is not None:
        # a copy (index arrays copy; slices would be views): the take keeps what was read
        obs = drop_garbage(obs.rows(np.arange(obs.n_frames)))
        info["dropped"] = dict(obs.dropped)
        solve_hands = _hands_solver() if with_hands else None
        if solve_hands is not None:
            # the hand helper's HandSolution: rotations of its joints, per-group sources, counts
            with stage("solving the wrists and fingers from the camera"):
                solution = solve_hands(out, take, hand_options(run))
            out = solution.apply(out)
            for g, codes in solution.source.items():
                if g in sources:
                    sources[g] = np.asarray(codes, np.int8)
            # wrists and fingers the capture measured (they move) are left as captured
            hand = [j for j, nm in enumerate(motion.skeleton.names) if joint_group(nm) in HAND_GROUPS]
            measured = [j for j, moves in zip(hand, moving_columns(motion.rotations[:, hand])) if moves]
            if measured:
                out.rotations[:, measured] = motion.rotations[:, measured]
                report["measured"] = [motion.skeleton.names[j] for j in measured]
                for g in HAND_GROUPS:
                    if all(j in measured for j in hand if joint_group(motion.skeleton.names[j]) == g):
                        sources[g][:] = SOURCE_ARKIT
            report["hands"] = solution.stats
        elif with_hands:
            report["hands"] = "no hand solver in this build"
        names = motion.skeleton.names
        if with_head and "head_joint" in names and moving_columns(motion.rotations[:, [names.index("head_joint")]])[0]:
            # ARKit never turns the head on its neck; a source that does measured it
            report["head"] = "measured: the captured head moves on its neck"
        elif with_head:
            from .head import solve_head

            with stage("solving the head from the face"):
                head = solve_head(out, take, obs)
            if head is None:
                report["head"] = "no ARKit neck chain"
            else:
                sources["head"], report["head"] = head
    if with_feet:
        from .feet import solve_feet

        with stage("solving the feet from the floor"):
            feet = solve_feet(out, o.feet_params)
        if feet is None:
            report["feet"] = "no ARKit leg names"
        else:
            sources["left foot"], sources["right foot"] = feet["left"], feet["right"]
            info["floor_m"] = feet["floor_m"]
            report["feet"] = {"contact_frames": feet["contact_frames"]}
    out.info["extremities"] = info
    moved = {g for g, s in sources.items() if (s != SOURCE_ARKIT).any()}
    if "untracked" in out.info:
        out.info["untracked"] = [j for j in out.info["untracked"] if joint_group(j) not in moved]
    return out


def joint_group(name: str) -> str | None:
    """The GROUPS entry a joint belongs to (None: none of them).

    >>> joint_group("left_handIndex_2_joint"), joint_group("neck_3_joint"), joint_group("right_toes_joint")
    ('left fingers', 'head', 'right foot')
    """
    for side in ("left", "right"):
        if name == f"{side}_hand_joint":
            return f"{side} wrist"
        if name in (f"{side}_arm_joint", f"{side}_forearm_joint"):
            return f"{side} arm"
        if name.startswith(f"{side}_hand"):
            return f"{side} fingers"
        if name in (f"{side}_foot_joint", f"{side}_toes_joint"):
            return f"{side} foot"
    if name.startswith("neck_") or name == "head_joint":
        return "head"
    return None
