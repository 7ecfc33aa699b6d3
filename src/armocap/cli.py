"""The ``armocap`` command: argument parsing only; every command calls the API."""

from __future__ import annotations

import json
import sys

import click

from . import api
from .convert import FLOOR_MODES, JOINT_SETS, ROOT_MODES, ConvertOptions
from .errors import ArmocapError
from .euler import ROTATION_ORDERS
from .summary import format_summary


def _progress_bar(label: str):
    """A tqdm bar on a terminal for work that takes over a second; nothing when piped."""
    from tqdm import tqdm

    state: dict = {}

    def update(done: int, total: int) -> None:
        if "bar" not in state:
            state["bar"] = tqdm(total=total, desc=label, unit="frame", delay=1.0, leave=False,
                                disable=not sys.stderr.isatty(), file=sys.stderr)
        bar = state["bar"]
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update


def _report(summary: dict, as_json: bool) -> None:
    for w in summary.get("warnings", []):
        click.echo(f"warning: {w}", err=True)
    if as_json:
        click.echo(json.dumps({k: v for k, v in summary.items() if k != "warnings"}, default=str))
    else:
        for line in format_summary(summary):
            click.echo(line)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="armocap")
def cli() -> None:
    """Turn ARKit body-tracking takes into correct motion data (BVH)."""


@cli.command()
@click.argument("input", required=False)
@click.option("-o", "--output", required=True, help="Output file; its ending picks the kind (.bvh, .take.json, .take.jsonl, .take.bin).")
@click.option("--sample", is_flag=True, help="Use the built-in synthetic sample take as INPUT.")
@click.option("--root", type=click.Choice(ROOT_MODES), default="start", show_default=True,
              help="Root motion: relative to the first tracked frame, as captured, or without horizontal travel.")
@click.option("--floor", type=click.Choice(FLOOR_MODES), default="auto", show_default=True,
              help="auto: lowest foot or toe over the take touches y = 0; none: keep ARKit's heights.")
@click.option("--units", type=click.Choice(["m", "cm"]), default="m", show_default=True, help="BVH output unit.")
@click.option("--rotation-order", type=click.Choice(ROTATION_ORDERS, case_sensitive=False), default=None,
              help="BVH Euler order [default: ZXY for takes, the input's own for BVH].")
@click.option("--joints", type=click.Choice(JOINT_SETS), default="body", show_default=True,
              help="body: solved joints and what reaches them; all: the 91 joints.")
@click.option("--freeze-untracked", is_flag=True, help="Write joints that never move as zero rotation.")
@click.option("--fps", type=float, default=None, help="Output frame rate [default: the take's].")
@click.option("--input-units", default=None, help="Unit of an input BVH: m, cm, mm, in, cmu or metres per unit [default: guessed].")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
def convert(input, output, sample, root, floor, units, rotation_order, joints, freeze_untracked, fps, input_units, as_json):
    """Convert INPUT (a take or a BVH) to OUTPUT, and print a short summary."""
    if sample == (input is not None):
        raise ArmocapError("give either INPUT or --sample")
    source = api.sample_take() if sample else input
    options = ConvertOptions(root=root, floor=floor, joints=joints, freeze_untracked=freeze_untracked, fps=fps)
    summary = api.convert_file(source, output, options, rotation_order=rotation_order, units=units,
                               input_units=_units(input_units), progress=_progress_bar("writing"))
    _report(summary, as_json)
    if not as_json:
        click.echo(f"wrote {output}")


@cli.command()
@click.argument("input")
@click.option("--input-units", default=None, help="Unit of an input BVH [default: guessed].")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
def info(input, input_units, as_json):
    """Print the summary of a take or BVH file."""
    _report(api.info(input, input_units=_units(input_units)), as_json)


@cli.command()
@click.option("-o", "--output", required=True, help="A take file (.take.json, .take.jsonl, .take.bin) or .bvh.")
def sample(output):
    """Write the built-in synthetic sample take."""
    summary = api.write_sample(output)
    _report(summary, False)
    click.echo(f"wrote {output}")


def _units(value: str | None):
    if value is None:
        return None
    try:
        return float(value)
    except ValueError:
        return value


def main() -> None:
    """Entry point: user errors become one line on stderr and exit status 2."""
    try:
        cli.main(standalone_mode=False)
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


if __name__ == "__main__":
    main()
