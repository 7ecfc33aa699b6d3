"""The pairing QR code: what the recorder app scans to find ``armocap serve``.

It holds a URI ``armocap://pair?addr=HOST:PORT[&addr=...]&code=NNNNNN`` - every LAN
address of the computer, tried in order, and the six-digit pairing code - which the
app's ``Pairing.scanned`` reads (ios/Sources/ArmocapKit/Pairing.swift). ``segno`` makes
the code; the terminal form is two modules a character (Unicode half blocks).
"""

from __future__ import annotations

import io
from urllib.parse import quote, urlencode


def pairing_uri(hosts: list[str], port: int, code: str | None) -> str:
    """The URI for ``hosts`` (IPv4, IPv6 or names) on ``port``; ``code`` None leaves it
    out (a QR code shown to a page on another machine should not hand out the code).

    >>> pairing_uri(["192.168.1.20", "fe80::1"], 7798, "123456")
    'armocap://pair?addr=192.168.1.20%3A7798&addr=%5Bfe80%3A%3A1%5D%3A7798&code=123456'
    """
    items = [("addr", f"[{h}]:{port}" if ":" in h else f"{h}:{port}") for h in hosts]
    if code is not None:
        items.append(("code", code))
    return "armocap://pair?" + urlencode(items, quote_via=quote)


def _qr(uri: str):
    import segno  # imported when a QR code is made: serve only

    return segno.make(uri, error="m")


def qr_terminal(uri: str) -> list[str]:
    """The QR code as lines of text for a terminal (light modules drawn, for a dark
    background; a scanner reads the inverted code as well)."""
    out = io.StringIO()
    _qr(uri).terminal(out=out, compact=True, border=2)
    return out.getvalue().rstrip("\n").split("\n")


def qr_svg(uri: str) -> str:
    """The QR code as a standalone SVG document (black on white, with its XML
    namespace: a browser's <img> shows nothing without it), for the monitor page."""
    out = io.BytesIO()
    _qr(uri).save(out, kind="svg", scale=5, border=4, dark="#000", light="#fff")
    return out.getvalue().decode()


def qr_png(uri: str, path) -> None:
    """The QR code as a PNG file (tests decode it with an independent reader)."""
    _qr(uri).save(str(path), kind="png", scale=8, border=4)
