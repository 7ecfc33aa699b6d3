"""The ``armocap`` command: argument parsing only; every command calls the API."""

from __future__ import annotations

import json
import sys
from typing import TYPE_CHECKING

import click

from .choices import (
    ARKIT_FPS,
    BVH_UNITS,
    CLEAN_PRESETS,
    EXTREMITY_MODES,
    FINGER_MODES,
    FINGER_SEED,
    FLOOR_MODES,
    JOINT_SETS,
    LIVE_PRESETS,
    MAX_SAMPLE_SECONDS,
    RIG_PRESETS,
    ROOT_MODES,
    ROTATION_ORDERS,
    SERVE_PORT,
    VMC_PORT,
)
from .errors import ArmocapError
from .progress import reporting, stage

if TYPE_CHECKING:
    from .convert import ConvertOptions

# The library (numpy, scipy) is imported when a command runs, not for --help.


class _Lazy:
    """A module imported on first attribute use."""

    def __init__(self, name: str):
        self._name = name

    def __getattr__(self, attr):
        from importlib import import_module

        return getattr(import_module(self._name, __package__), attr)


api = _Lazy(".api")
lab_files = _Lazy(".lab.files")


def format_summary(summary):
    from .summary import format_summary as fmt

    return fmt(summary)


def _name(path) -> str:
    """A file's name as the progress line shows it."""
    import os

    return os.path.basename(str(path))


def _progress_bar(label: str, quiet: bool = False):
    """A tqdm bar on a terminal for work that takes over a second; nothing (None) when
    piped or ``quiet`` (``--json``). tqdm is imported by the first update (0.1 s)."""
    if quiet or not sys.stderr.isatty():
        return None
    state: dict = {}

    def update(done: int, total: int) -> None:
        if "bar" not in state:
            from tqdm import tqdm

            state["bar"] = tqdm(total=total, desc=label, unit="frame", delay=1.0, leave=False, file=sys.stderr)
        bar = state["bar"]
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update


def _report(summary: dict, as_json: bool) -> None:
    for g in summary.get("guesses", []):
        click.echo(f"guess: {g}", err=True)
    for w in summary.get("warnings", []):
        click.echo(f"warning: {w}", err=True)
    if as_json:
        click.echo(json.dumps({k: v for k, v in summary.items() if k != "warnings"}, default=str))
    else:
        for line in format_summary(summary):
            click.echo(line)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="armocap")
@click.option(
    "--debug",
    is_flag=True,
    help="On an internal error, show the traceback; show Blender's log on stderr (allowed anywhere on the line).",
)
def cli(debug: bool) -> None:
    """Turn ARKit body-tracking takes into correct motion data: BVH, glTF, USD, FBX, tables."""


def _options(*decorators):
    """Several click options as one decorator: a group shared by commands."""

    def apply(f):
        for d in reversed(decorators):
            f = d(f)
        return f

    return apply


CONVERSION_OPTIONS = _options(
    click.option(
        "--root",
        type=click.Choice(ROOT_MODES),
        default=None,
        help="Root motion: relative to the first (tracked) frame, as captured, or without horizontal travel"
        " [default: start for a take, world for a BVH (as the file has it)].",
    ),
    click.option(
        "--floor",
        type=click.Choice(FLOOR_MODES),
        default=None,
        help="auto: lowest foot or toe over the motion touches y = 0; none: keep the input's heights"
        " [default: auto for a take, none for a BVH].",
    ),
    click.option(
        "--units",
        type=click.Choice(list(BVH_UNITS)),
        default=None,
        help="BVH output unit [default: an input BVH's own, else m].",
    ),
    click.option(
        "--rotation-order",
        type=click.Choice(ROTATION_ORDERS, case_sensitive=False),
        default=None,
        help="BVH Euler order [default: ZXY for takes, the input's own for BVH].",
    ),
    click.option(
        "--joints",
        type=click.Choice(JOINT_SETS),
        default="body",
        show_default=True,
        help="body: solved joints and what reaches them (wrists, head and feet included); all: the 91 joints "
        "(fingers too: the solved fingers need it).",
    ),
    click.option("--freeze-untracked", is_flag=True, help="Write joints that never move as zero rotation."),
    click.option(
        "--extremities",
        type=click.Choice(EXTREMITY_MODES),
        default="auto",
        show_default=True,
        help="Solve the joints ARKit freezes: auto: the head, for takes with camera observations (what the "
        "lab measured to help); on: wrists, fingers, head and feet, the feet also without observations; off: never.",
    ),
    click.option("--fps", type=float, default=None, help="Output frame rate [default: the take's]."),
    click.option(
        "--input-units",
        default=None,
        help="Unit of an input BVH: m, cm, mm, in, cmu or metres per unit [default: guessed from the figure's height].",
    ),
    click.option(
        "--input-up",
        type=click.Choice(["y", "z"]),
        default=None,
        help="Up axis of an input BVH [default: guessed: the one along which the head is above the feet].",
    ),
    click.option(
        "--rig",
        default="arkit",
        show_default=True,
        help=f"Target rig: {', '.join(RIG_PRESETS)}, or a rig file (.json, .bvh, .glb).",
    ),
)

CLEANING_OPTIONS = _options(
    click.option(
        "--preset",
        type=click.Choice(CLEAN_PRESETS),
        default="offline",
        show_default=True,
        help="offline: whole-take, zero-phase; live: frame by frame (causal); none: unchanged.",
    ),
    click.option(
        "--delay-frames",
        type=int,
        default=0,
        show_default=True,
        help="With --preset live: frames of look-ahead (latency) for the fixed-lag smoother.",
    ),
    click.option("--no-detect", is_flag=True, help="Skip glitch detection."),
    click.option("--no-fill", is_flag=True, help="Do not bridge lost frames and glitches."),
    click.option("--no-smooth", is_flag=True, help="Do not smooth."),
    click.option("--no-feet", is_flag=True, help="Do not lock the feet."),
    click.option(
        "--max-gap", type=float, default=1.0, show_default=True, help="Longest gap (s) bridged; longer ones are held."
    ),
)


def _conversion(root, floor, joints, freeze_untracked, fps, **_) -> ConvertOptions:
    from .convert import ConvertOptions

    return ConvertOptions(root=root, floor=floor, joints=joints, freeze_untracked=freeze_untracked, fps=fps)


def _extremities(extremities="auto", **_):
    from .extremities import ExtremityOptions

    return ExtremityOptions(enable=extremities)


def _cleaning(preset, delay_frames, no_detect, no_fill, no_smooth, no_feet, max_gap, **_):
    from .clean.pipeline import CleanOptions

    return CleanOptions(
        preset=preset,
        detect=not no_detect,
        fill=not no_fill,
        smooth=not no_smooth,
        feet=not no_feet,
        max_gap_s=max_gap,
        delay_frames=delay_frames,
    )


@cli.command()
@click.argument("input", required=False)
@click.option(
    "-o",
    "--output",
    required=True,
    help="Output file; its ending picks the kind: .bvh, .gltf/.glb, .usda/.usdc/.usdz, .fbx, .csv, .parquet, "
    "or a take form (.take.json, .take.jsonl, .take.bin).",
)
@click.option("--sample", is_flag=True, help="Use the built-in synthetic sample take as INPUT.")
@CONVERSION_OPTIONS
@click.option("--clean", "do_clean", is_flag=True, help="Clean the motion too (the cleaning options below apply).")
@CLEANING_OPTIONS
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
def convert(input, output, sample, do_clean, as_json, **o):
    """Convert INPUT (a take or a BVH) to OUTPUT, and print a short summary."""
    if sample == (input is not None):
        raise ArmocapError("give either INPUT or --sample")
    source = api.sample_take() if sample else input
    common = dict(
        rotation_order=o["rotation_order"],
        units=o["units"],
        input_units=_units(o["input_units"]),
        progress=_progress_bar("writing", as_json),
        rig=o["rig"],
        extremities=_extremities(**o),
        input_up=o["input_up"],
    )
    with reporting(not as_json):  # what it is doing, on a terminal only
        if do_clean:
            summary = api.clean_file(source, output, _cleaning(**o), _conversion(**o), **common)
        else:
            summary = api.convert_file(source, output, _conversion(**o), **common)
    _report(summary, as_json)
    if not as_json:
        click.echo(f"wrote {output}")


@cli.command()
@click.argument("input")
@click.option("-o", "--output", required=True, help="The cleaned motion (.bvh, .glb, .usdz, .fbx, .csv, ...).")
@CLEANING_OPTIONS
@CONVERSION_OPTIONS
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
def clean(input, output, as_json, **o):
    """Clean a take or BVH: reject misdetections, fill gaps, smooth, plant the feet."""
    with reporting(not as_json):  # what it is doing, on a terminal only
        summary = api.clean_file(
            input,
            output,
            _cleaning(**o),
            _conversion(**o),
            o["rotation_order"],
            o["units"],
            _units(o["input_units"]),
            progress=_progress_bar("writing", as_json),
            rig=o["rig"],
            extremities=_extremities(**o),
            input_up=o["input_up"],
        )
    _report(summary, as_json)
    if not as_json:
        c = summary["cleaning"]
        parts = [f"{k.replace('_', ' ')}: {v}" for k, v in c.items() if not isinstance(v, dict)]
        click.echo("cleaning: " + ", ".join(parts))
        feet = c.get("feet", {})
        if "contact_frames" in feet:
            from .summary import feet_line  # here: numpy stays out of `armocap --help`

            click.echo(feet_line(feet))
        click.echo(f"wrote {output}")


@cli.command()
@click.argument("inputs", nargs=-1, required=True)
@click.option("-o", "--output", "outdir", required=True, help="Output folder; names mirror the input tree.")
@click.option(
    "--to",
    "to",
    default="bvh",
    show_default=True,
    help="Output kinds, comma-separated: bvh, glb, gltf, usdz, usda, usdc, fbx, csv, parquet.",
)
@CONVERSION_OPTIONS
@click.option("--clean", "do_clean", is_flag=True, help="Clean every motion (the cleaning options below apply).")
@CLEANING_OPTIONS
@click.option(
    "--report", "with_report", is_flag=True, help="Write each take's report page and OUTPUT/index.html over the batch."
)
@click.option("--jobs", type=int, default=None, help="Processes [default: the cores].")
@click.option(
    "--scheduler",
    default=None,
    help="Run on a Dask cluster: its scheduler's address (tcp://HOST:8786), or 'local' for a local one.",
)
@click.option("--force", is_flag=True, help="Redo every input, also those done before.")
@click.option(
    "--state",
    default=None,
    help="With OUTPUT a URL: the local folder for the manifest and lock [default: .armocap-batch/<digest>].",
)
@click.option("--json", "as_json", is_flag=True, help="Print the records as JSON lines instead of a table.")
def batch(inputs, outdir, to, do_clean, with_report, jobs, scheduler, force, state, as_json, **o):
    """Convert (and clean) many takes and BVH files: files, folders, globs or URLs.

    A re-run skips what is done and redoes what changed or failed; the manifest
    OUTPUT/armocap-batch.json (and .csv) holds one record per input. Exit status 1
    when any input failed."""
    import os

    from .batch import Settings, default_state, output_kinds, run_batch
    from .batch.plan import is_url
    from .batch.terminal import print_table, progress_bar

    options = _conversion(**o)
    options.check()
    cleaning = _cleaning(**o) if do_clean else None
    if cleaning is not None:
        cleaning.check()
    settings = Settings(
        tuple(output_kinds(to)),
        options,
        cleaning,
        None if o["rig"] == "arkit" else o["rig"],
        o["rotation_order"],
        o["units"],
        _units(o["input_units"]),
        with_report,
        outdir if is_url(outdir) else os.path.abspath(outdir),
        o["input_up"],
    )
    state = os.path.abspath(state or default_state(settings.outdir))
    bar = progress_bar()
    try:
        result = run_batch(list(inputs), settings, jobs, scheduler, force, progress=bar, state=state)
    except KeyboardInterrupt:
        bar.close()
        click.echo(
            f"armocap batch: interrupted; {bar.done} inputs are recorded in {state}/armocap-batch.json"
            " (run the same command again to finish)",
            err=True,
        )
        sys.exit(130)
    finally:
        bar.close()
    print_table(result, state, as_json, echo=click.echo)
    if result.failed:
        sys.exit(1)


@cli.command()
@click.argument("input")
@click.option("--input-units", default=None, help="Unit of an input BVH [default: guessed from the figure's height].")
@click.option(
    "--input-up", type=click.Choice(["y", "z"]), default=None, help="Up axis of an input BVH [default: guessed]."
)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
def info(input, input_units, input_up, as_json):
    """Print the summary of a take or BVH file (a BVH's figure height and up axis too)."""
    with reporting(not as_json), stage(f"reading {_name(input)}"):
        summary = api.info(input, input_units=_units(input_units), input_up=input_up)
    _report(summary, as_json)


@cli.command()
@click.option("-o", "--output", required=True, help="A take file (.take.json, .take.jsonl, .take.bin) or .bvh.")
@click.option(
    "--seconds",
    type=click.FloatRange(min=0.05, max=MAX_SAMPLE_SECONDS),
    default=8.0,
    show_default=True,
    help="Length of the take (a long one for trying long-take speed and memory).",
)
@click.option(
    "--seed", type=int, default=7, show_default=True, help="Seed of its jitter (the same seed, the same take)."
)
def sample(output, seconds, seed):
    """Write the built-in synthetic sample take."""
    with reporting(), stage(f"making a {seconds:g}-second sample take"):
        summary = api.write_sample(output, seconds=seconds, seed=seed)
    _report(summary, False)
    click.echo(f"wrote {output}")


@cli.command("retarget-reference")
@click.argument("reference")
@click.option("-o", "--output", required=True, help="The truth take (.take.json, .take.jsonl, .take.bin).")
@click.option(
    "--fps", type=float, default=ARKIT_FPS, show_default=True, help="Rate of the truth take (ARKit: about 60)."
)
@click.option("--input-units", default=None, help="Unit of the reference BVH [default: guessed].")
@click.option(
    "--map",
    "name_map",
    default=None,
    help="A name map file (.json, docs/accuracy-lab.md) [default: a built-in one, or one made from the joint names].",
)
@click.option(
    "--fingers",
    type=click.Choice(FINGER_MODES),
    default=FINGER_MODES[0],
    show_default=True,
    help="Finger truth: made-up motion (open, fist, grasp, point; the clips have no fingers) or none (straight).",
)
@click.option("--finger-seed", type=int, default=FINGER_SEED, show_default=True, help="Seed of the procedural fingers.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
def retarget_reference(reference, output, fps, input_units, name_map, fingers, finger_seed, as_json):
    """Map a reference BVH (CMU, Bandai Namco, Mixamo, Xsens, ...) onto ARKit's skeleton as ground truth."""
    with reporting(not as_json), stage(f"retargeting {_name(reference)} onto ARKit's skeleton"):
        s = lab_files.retarget_reference_file(
            reference,
            output,
            fps=fps,
            input_units=_units(input_units),
            name_map=name_map,
            fingers=fingers,
            finger_seed=finger_seed,
        )
    if as_json:
        click.echo(json.dumps(s, default=str))
        return
    click.echo(f"map: {s['map']}   skeleton scale: {s['scale']:.3f}   frames: {s['frames']} at {s['fps']:g} fps")
    click.echo(
        f"bone-direction error of the mapping: max {s['bone_error_deg_max']:.3f} deg"
        f" over {len(s['bone_error_deg'])} bones"
    )
    for chain, err in s["chain_error_deg"].items():
        click.echo(f"  chain {chain}: {err:.2f} deg between the whole ARKit and reference chains")
    click.echo(f"fingers: {s['fingers']}")
    click.echo(f"wrote {output}")


@cli.command()
@click.argument("reference")
@click.option("-o", "--output", required=True, help="The simulated capture (a take file).")
@click.option("--truth", "truth_output", default=None, help="Also write the truth on ARKit's skeleton here.")
@click.option("--labels", "labels_output", default=None, help="Labels file [default: beside OUTPUT, .labels.json].")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--strength", type=float, default=1.0, show_default=True, help="Scale every failure's strength and rate.")
@click.option("--camera-distance", type=float, default=None, help="Metres from the performer [default 3].")
@click.option("--camera-height", type=float, default=None, help="Metres above the floor [default 1].")
@click.option("--camera-azimuth", type=float, default=None, help="Degrees round the performer [default 0: in front].")
@click.option(
    "--handheld",
    is_flag=True,
    help="A phone in the hand: it walks and sways round the performer (its pose is in the take per frame).",
)
@click.option(
    "--portrait",
    is_flag=True,
    help="The phone held upright: the sensor image lies sideways and Vision is given the 'right' orientation.",
)
@click.option(
    "--no-vision",
    "no_vision",
    is_flag=True,
    help="No Vision-like hand and face observations (they are made by default).",
)
@click.option("--vision-hz", type=float, default=None, help="Images Vision analyses a second [default 15].")
@click.option("--input-units", default=None, help="Unit of the reference BVH [default: guessed].")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
def simulate(
    reference,
    output,
    truth_output,
    labels_output,
    seed,
    strength,
    camera_distance,
    camera_height,
    camera_azimuth,
    handheld,
    portrait,
    no_vision,
    vision_hz,
    input_units,
    as_json,
):
    """An ARKit-like capture of a reference BVH, with labelled failures and Vision-like observations."""
    from .lab.simulate import SimParams

    params = SimParams(handheld=handheld, portrait=portrait, vision=not no_vision).scaled(strength)
    for attr, value in (
        ("camera_distance", camera_distance),
        ("camera_height", camera_height),
        ("camera_azimuth_deg", camera_azimuth),
        ("vision_hz", vision_hz),
    ):
        if value is not None:
            setattr(params, attr, value)
    with reporting(), stage(f"simulating an ARKit capture of {_name(reference)}"):
        s = lab_files.simulate_file(reference, output, truth_output, labels_output, seed, params, _units(input_units))
    if as_json:
        click.echo(json.dumps(s, default=str))
        return
    for w in s["warnings"]:
        click.echo(f"warning: {w}", err=True)
    for line in format_summary(s):
        click.echo(line)
    click.echo("labelled frames: " + ", ".join(f"{k} {v}" for k, v in s["labelled_frames"].items()))
    click.echo(f"wrote {output} and {s['labels']}" + (f" and {truth_output}" if truth_output else ""))


@cli.command()
@click.argument("candidate")
@click.option("--reference", required=True, help="The truth (take or BVH) on the same skeleton.")
@click.option("--json", "as_json", is_flag=True, help="One JSON object on stdout, per-joint and per-frame values too.")
@click.option("--input-units", default=None, help="Unit of input BVH files [default: guessed].")
def evaluate(candidate, reference, as_json, input_units):
    """Compare a motion with a reference: MPJPE, PA-MPJPE, MPJAE, jitter, foot skate ..."""
    with reporting(not as_json), stage(f"comparing {_name(candidate)} with {_name(reference)}"):
        m = lab_files.evaluate_files(candidate, reference, _units(input_units))
    if as_json:
        click.echo(json.dumps(m))
        return
    rows = [
        ("frames", "frames", "{:.0f}"),
        ("MPJPE (root-aligned)", "mpjpe_mm", "{:.1f} mm"),
        ("PA-MPJPE", "pa_mpjpe_mm", "{:.1f} mm"),
        ("MPJAE, solved joints", "mpjae_deg", "{:.1f} deg"),
        ("MPJAE, hips knees shoulders elbows", "mpjae_limbs_deg", "{:.1f} deg"),
        ("root error", "root_error_mm", "{:.1f} mm"),
        ("acceleration error", "accel_error", "{:.2f} m/s^2"),
        ("jitter (mean jerk)", "jitter", "{:.1f} m/s^3"),
        ("  the reference's", "jitter_reference", "{:.1f} m/s^3"),
        ("foot skate", "foot_skate_mm", "{:.2f} mm/frame"),
        ("  the reference's", "foot_skate_reference_mm", "{:.2f} mm/frame"),
        ("bone length sd", "bone_length_sd_mm", "{:.2f} mm"),
    ]
    for label, key, fmt in rows:
        click.echo(f"{label:<36}{fmt.format(m[key])}")


@cli.command()
@click.argument("input")
@click.option("-o", "--output", required=True, help="The HTML page (self-contained, opens offline).")
@click.option("--reference", default=None, help="The truth, for metrics and side-by-side playback.")
@click.option("--cleaned", default=None, help="A cleaned version, shown beside the raw capture.")
@click.option("--png", default=None, help="Also write the plots as PNG files into this folder.")
@click.option("--input-units", default=None, help="Unit of input BVH files [default: guessed].")
@click.option(
    "--labels", default=None, help="The simulator's labels of INPUT [default: the .labels.json beside it, if any]."
)
def report(input, output, reference, cleaned, png, input_units, labels):
    """A report a user reads at a glance: playback, timeline of problems, angles, metrics."""
    with reporting(), stage(f"making the report of {_name(input)}"):
        s = lab_files.report_file(input, output, reference, cleaned, png, _units(input_units), labels)
    click.echo(
        f"{s['frames']} frames shown; {s['lost_gaps']} lost-tracking gap(s), {s['glitch_stretches']} glitch stretch(es)"
    )
    if s["metrics"]:
        for name, m in s["metrics"].items():
            click.echo(
                f"{name}: MPJPE {m['mpjpe_mm']:.1f} mm, MPJAE {m['mpjae_deg']:.1f} deg, jitter {m['jitter']:.0f} m/s^3"
            )
    click.echo(f"wrote {output}" + (f" and {len(s['png'])} PNG files in {png}" if png else ""))


@cli.command("serve")
@click.option(
    "--port", type=int, default=SERVE_PORT, show_default=True, help="The port the phone and the monitor page use."
)
@click.option(
    "--bind", default="0.0.0.0", show_default=True, help="The address to listen on (0.0.0.0: every interface)."
)
@click.option(
    "--vmc",
    "vmc",
    multiple=True,
    default=[f"127.0.0.1:{VMC_PORT}"],
    show_default=True,
    help="A VMC receiver HOST:PORT (VSeeFace, Warudo, VMC4B, EVMC4U, VMC4UE); repeat for several. With "
    "--performers N: one per performer in order, or one whose port + 2 k performer k gets.",
)
@click.option("--no-vmc", is_flag=True, help="Send no VMC.")
@click.option(
    "--no-bundle", is_flag=True, help="One VMC message per datagram (for receivers that cannot read bundles)."
)
@click.option(
    "--record", "record", default=None, help="Record every connection's raw frames into this folder (.take.jsonl)."
)
@click.option("--preset", type=click.Choice(LIVE_PRESETS), default="live", show_default=True, help="Live cleaning.")
@click.option(
    "--delay-frames",
    type=int,
    default=0,
    show_default=True,
    help="Frames of look-ahead for smoother output (each costs one frame of latency).",
)
@click.option("--rig", default="unity-humanoid", show_default=True, help="The VMC bone map: a rig preset or rig file.")
@click.option(
    "--avatar",
    default=None,
    help="The avatar's .vrm or .glb (VRM 0 or 1): VMC's root height and travel fit its hip height "
    "[default: the take's hips 1:1, an avatar of the performer's size].",
)
@click.option("--code", default=None, help="The six-digit pairing code [default: a random one].")
@click.option("--performers", type=int, default=1, show_default=True, help="How many phones may stream at once.")
@click.option(
    "--allow-origin",
    "allow_origins",
    multiple=True,
    help="A browser origin (http://NAME:PORT) besides serve's own whose pages may open its WebSockets.",
)
@click.option(
    "--extremities",
    type=click.Choice(EXTREMITY_MODES),
    default="auto",
    show_default=True,
    help="Solve the joints ARKit freezes frame by frame: auto: the head, once camera observations arrive; on: "
    "wrists, fingers, head and feet, the feet also without them; off: never.",
)
def serve_cmd(
    port,
    bind,
    vmc,
    no_vmc,
    no_bundle,
    record,
    preset,
    delay_frames,
    rig,
    avatar,
    code,
    performers,
    allow_origins,
    extremities,
):
    """Take a phone's live stream (tyrax-mocap or armocap's recorder), clean it and drive VMC tools."""
    from .live.server import ServeOptions, serve_forever
    from .live.vmc import parse_target

    targets = [] if no_vmc else [parse_target(v) for v in vmc]
    options = ServeOptions(
        port=port,
        bind=bind,
        vmc=targets,
        vmc_bundle=not no_bundle,
        record=record,
        preset=preset,
        delay_frames=delay_frames,
        rig=rig,
        code=code,
        performers=performers,
        allow_origins=list(allow_origins),
        extremities=extremities,
        avatar=avatar,
    )
    serve_forever(options, echo=lambda line: click.echo(line))


@cli.command("stream")
@click.argument("take")
@click.option("--to", "to", required=True, help="The server's HOST:PORT (as armocap serve prints it).")
@click.option("--code", required=True, help="The pairing code the server prints.")
@click.option("--protocol", type=click.Choice(["armocap", "tyrax"]), default="armocap", show_default=True)
@click.option("--speed", type=float, default=1.0, show_default=True, help="Times real time.")
@click.option("--loop", is_flag=True, help="Play the take over and over until Ctrl-C.")
def stream_cmd(take, to, code, protocol, speed, loop):
    """Play a take to a live server in real time, as a phone would."""
    import asyncio

    from .io.formats import load
    from .live.stream import stream_take
    from .take import Take

    data = load(take)
    if not isinstance(data, Take):
        raise ArmocapError("stream plays takes (.take.json, .take.jsonl, .take.bin, .tmocap), not BVH", take)
    to = to if ":" in to else f"{to}:{SERVE_PORT}"
    result = asyncio.run(stream_take(data, to, code, protocol, speed, loops=10**9 if loop else 1))
    click.echo(f"sent {result['frames']} frames in {result['seconds']:.1f} s to {to}")


def _units(value: str | None):
    if value is None:
        return None
    try:
        return float(value)
    except ValueError:
        return value


def _command_name(args: list[str]) -> str:
    """The subcommand in ``args`` (the first word that is not an option), for messages."""
    return next((a for a in args if not a.startswith("-")), "armocap")


def _internal_error(args: list[str], error: BaseException, debug: bool) -> None:
    """A bug, not bad input: one line (the traceback with ``--debug``), exit status 3.

    With ARMOCAP_CRASH_LOG set to a file, the traceback is appended there too (the test
    suite sets it and fails on any entry)."""
    import os
    import traceback

    text = traceback.format_exc()
    log = os.environ.get("ARMOCAP_CRASH_LOG")
    if log:
        with open(log, "a", encoding="utf-8") as f:
            f.write(f"$ armocap {' '.join(args)}\n{text}\n")
    if debug:
        click.echo(text.rstrip(), err=True)
    what = f"{type(error).__name__}: {error}".splitlines()[0][:300] if str(error) else type(error).__name__
    click.echo(f"armocap: internal error in {_command_name(args)}: {what}; please report it", err=True)
    sys.exit(3)


def main() -> None:
    """Entry point: user errors become one line on stderr and exit status 2; a bug
    becomes one line and exit status 3 (``--debug`` anywhere shows its traceback)."""
    args = sys.argv[1:]
    debug = "--debug" in args
    args = [a for a in args if a != "--debug"]
    if debug:  # the libraries' own logs (Blender's) on stderr, in batch's workers too
        import os

        os.environ["ARMOCAP_DEBUG"] = "1"  # io.blender.DEBUG_ENV (not imported: --help stays light)
    try:
        cli.main(args=args, prog_name="armocap", standalone_mode=False)
    except ArmocapError as e:
        click.echo(f"armocap: error: {e}", err=True)
        sys.exit(2)
    except click.exceptions.Abort:
        click.echo("armocap: aborted", err=True)
        sys.exit(130)
    except click.ClickException as e:
        e.show()
        sys.exit(2)
    except KeyboardInterrupt:
        click.echo("armocap: interrupted; nothing was written", err=True)
        sys.exit(130)
    except MemoryError:
        click.echo("armocap: error: out of memory", err=True)
        sys.exit(2)
    except Exception as e:  # noqa: BLE001  (the last resort: no traceback for users)
        _internal_error(args, e, debug)


if __name__ == "__main__":
    main()
