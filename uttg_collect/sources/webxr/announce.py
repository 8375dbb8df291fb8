"""What the operator reads in the terminal: the page's URL (with its token), a QR code of it for the phone's
camera, and the certificate fingerprint to compare with the browser's."""

from __future__ import annotations

import io
import sys
from typing import TextIO

from uttg_collect.sources.webxr.security import Certificate, lan_address


def page_url(scheme: str, host: str, port: int, token: str) -> str:
    """The URL a device opens; a wildcard bind is announced by the LAN address a phone can reach."""
    shown = host
    if host in ("", "0.0.0.0", "::"):
        shown = lan_address() or "127.0.0.1"
    if ":" in shown:
        shown = f"[{shown}]"
    return f"{scheme}://{shown}:{port}/?token={token}"


def qr_text(url: str) -> str:
    """The QR code of ``url`` as terminal text (two characters per module, dark on light)."""
    import qrcode

    qr = qrcode.QRCode(border=2)
    qr.add_data(url)
    qr.make(fit=True)
    out = io.StringIO()
    qr.print_ascii(out=out, invert=True)
    return out.getvalue()


def announce(url: str, cert: Certificate | None, out: TextIO | None = None, qr: bool = True) -> None:
    out = out if out is not None else sys.stderr
    lines = ["", f"webxr: open this URL on the phone or headset: {url}"]
    if cert is not None:
        lines.append(f"webxr: TLS certificate SHA-256 fingerprint {cert.fingerprint}")
        lines.append("webxr: the browser will warn about the self-signed certificate; accept it if it shows this")
    print("\n".join(lines), file=out)
    if qr:
        print(qr_text(url), file=out)
    out.flush()
