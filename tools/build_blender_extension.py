"""Build the Blender extension: one installable zip per platform, with armocap and the
libraries Blender lacks bundled as wheels (it installs offline: Edit > Preferences > Get
Extensions > Install from Disk).

    python tools/build_blender_extension.py [--platforms linux-x64,macos-arm64,macos-x64,windows-x64]
                                            [--out dist] [--wheelhouse DIR] [--offline]

Blender 4.2 and later run Python 3.11 and ship numpy; the zip bundles armocap (built
from this repository) and scipy (binary wheels for the platform, downloaded from PyPI
unless ``--offline``, which takes them from ``--wheelhouse`` only). armocap's other
dependencies serve its command line and live link, which the add-on does not load; polars
is left out too (large BVH files then parse with numpy, a little slower).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ADDON = REPO / "blender" / "armocap_extension"
PYTHON = "3.11"  # Blender 4.2 - 5.x
# Blender's platform names -> PyPI platform tags of scipy's binary wheels
PLATFORMS = {
    "linux-x64": ["manylinux_2_28_x86_64", "manylinux_2_17_x86_64", "manylinux2014_x86_64"],
    "macos-arm64": ["macosx_14_0_arm64", "macosx_12_0_arm64"],
    "macos-x64": ["macosx_14_0_x86_64", "macosx_10_14_x86_64"],
    "windows-x64": ["win_amd64"],
}
BUNDLED = ("scipy",)


def version() -> str:
    text = (REPO / "pyproject.toml").read_text()
    return next(line.split('"')[1] for line in text.splitlines() if line.startswith("version"))


def manifest(platform: str, wheels: list[str]) -> str:
    listed = ",\n  ".join(f'"./wheels/{w}"' for w in wheels)
    return f'''schema_version = "1.0.0"

id = "armocap"
version = "{version()}"
name = "armocap: ARKit takes"
tagline = "Import iPhone/iPad ARKit body tracking, converted and cleaned"
maintainer = "armocap developers"
type = "add-on"
website = "https://github.com/armocap/armocap"
tags = ["Animation", "Import-Export"]

blender_version_min = "4.2.0"
license = ["SPDX:MIT"]
platforms = ["{platform}"]

wheels = [
  {listed}
]

[permissions]
files = "Read ARKit takes and BVH files, write the quality report"
'''


def build_armocap_wheel(folder: Path) -> Path:
    """armocap as a wheel (pure Python: the package and its data files as in src/),
    written here directly - a wheel is a zip with its metadata - so the build needs
    neither the network nor the ``wheel`` package."""
    name = f"armocap-{version()}"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}-py3-none-any.whl"
    files: dict[str, bytes] = {}
    src = REPO / "src"
    for f in sorted((src / "armocap").rglob("*")):
        if f.is_file() and "__pycache__" not in f.parts and f.suffix not in (".pyc", ".pyo"):
            files[f.relative_to(src).as_posix()] = f.read_bytes()
    info = f"{name}.dist-info"
    files[f"{info}/METADATA"] = (
        f"Metadata-Version: 2.1\nName: armocap\nVersion: {version()}\nRequires-Python: >=3.11\n"
        "Summary: Apple ARKit body tracking to correct motion data\n"
    ).encode()
    files[f"{info}/WHEEL"] = (
        b"Wheel-Version: 1.0\nGenerator: armocap build_blender_extension\nRoot-Is-Purelib: true\nTag: py3-none-any\n"
    )
    record = [f"{n},sha256={_digest(data)},{len(data)}" for n, data in files.items()] + [f"{info}/RECORD,,"]
    files[f"{info}/RECORD"] = ("\n".join(record) + "\n").encode()
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for n, data in files.items():
            z.writestr(n, data)
    return path


def _digest(data: bytes) -> str:
    import base64
    import hashlib

    return base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()


def fetch_wheels(platform: str, folder: Path, wheelhouse: Path | None, offline: bool) -> list[Path]:
    """The bundled libraries' binary wheels for ``platform``, at the versions installed here."""
    out = []
    for name in BUNDLED:
        pin = f"{name}=={importlib.metadata.version(name)}"
        cmd = [
            sys.executable,
            "-m",
            "pip",
            "download",
            pin,
            "--no-deps",
            "--only-binary=:all:",
            "-q",
            "--python-version",
            PYTHON,
            "--implementation",
            "cp",
            "-d",
            str(folder),
        ]
        for tag in PLATFORMS[platform]:
            cmd += ["--platform", tag]
        if wheelhouse is not None:
            cmd += ["--find-links", str(wheelhouse)]
        if offline:
            cmd += ["--no-index"]
        before = set(folder.glob("*.whl"))
        subprocess.run(cmd, check=True)
        new = sorted(set(folder.glob(f"{name}-*.whl")) - before) or sorted(folder.glob(f"{name}-*.whl"))
        if not new:
            raise SystemExit(f"no {name} wheel for {platform}")
        out.append(new[-1])
    return out


def build(platform: str, out_dir: Path, wheelhouse: Path | None = None, offline: bool = False) -> Path:
    """The zip for one platform; its path."""
    if platform not in PLATFORMS:
        raise SystemExit(f"unknown platform {platform!r}; use {', '.join(PLATFORMS)}")
    with tempfile.TemporaryDirectory(prefix="armocap-ext-") as tmp:
        tmp = Path(tmp)
        wheels = [build_armocap_wheel(tmp / "armocap")] + fetch_wheels(platform, tmp / platform, wheelhouse, offline)
        out_dir.mkdir(parents=True, exist_ok=True)
        target = out_dir / f"armocap-{version()}-{platform}.zip"
        part = target.with_suffix(".zip.part")
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("blender_manifest.toml", manifest(platform, [w.name for w in wheels]))
            for f in sorted(ADDON.glob("*.py")):
                z.write(f, f.name)
            for w in wheels:
                z.write(w, f"wheels/{w.name}")
        part.replace(target)  # nothing half-written under the final name
        return target


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--platforms", default=",".join(PLATFORMS))
    ap.add_argument("--out", default=str(REPO / "dist"))
    ap.add_argument("--wheelhouse", default=None, help="a folder of wheels to take the bundled libraries from")
    ap.add_argument("--offline", action="store_true", help="only --wheelhouse, no PyPI")
    args = ap.parse_args()
    house = Path(args.wheelhouse) if args.wheelhouse else None
    for platform in [p.strip() for p in args.platforms.split(",") if p.strip()]:
        print(build(platform, Path(args.out), house, args.offline))


if __name__ == "__main__":
    main()
