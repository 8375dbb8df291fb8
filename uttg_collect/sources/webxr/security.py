"""Who may drive the robot: an access token in the URL, and TLS with a self-signed certificate for any bind
that is not loopback.

A phone on the LAN needs the server on a LAN address; browsers only offer WebXR to secure contexts
(``https://`` or ``http://localhost``), and an unencrypted token on Wi-Fi is no secret. So an exposed bind
requires TLS: a certificate is generated on first use (``cryptography``, ECDSA P-256, valid for the host's
names and addresses) and kept in ``cert_dir``; its SHA-256 fingerprint is printed so the operator can compare
it with what the browser shows before accepting it. The token (128 random bits) is checked in constant time.
"""

from __future__ import annotations

import base64
import datetime
import hashlib
import hmac
import ipaddress
import logging
import os
import secrets
import socket
import ssl
from dataclasses import dataclass
from pathlib import Path

from uttg_collect.sources.base import SourceConfigError, SourceStartError

logger = logging.getLogger(__name__)

TOKEN_BYTES = 16
MIN_TOKEN_CHARS = 16
CERT_NAME, KEY_NAME = "webxr-cert.pem", "webxr-key.pem"
CERT_DAYS = 825  # the longest validity Apple's browsers accept for a TLS server certificate


def default_cert_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "uttg_collect" / "webxr"


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback IP literals; ``0.0.0.0``, ``""`` and LAN addresses are exposed."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    return secrets.token_urlsafe(TOKEN_BYTES)


def check_token(given: str | None, expected: str) -> bool:
    return given is not None and hmac.compare_digest(given.encode("utf-8", "replace"), expected.encode("utf-8"))


def read_token(path: str) -> str:
    """A fixed token from a file (so a bookmarked URL keeps working); refuses short ones."""
    try:
        token = Path(path).expanduser().read_text().strip()
    except OSError as err:
        raise SourceConfigError(f"webxr: cannot read --source.token_file {path}: {err}") from err
    if len(token) < MIN_TOKEN_CHARS or not all(c.isalnum() or c in "-_" for c in token):
        raise SourceConfigError(
            f"webxr: the token in {path} must be at least {MIN_TOKEN_CHARS} URL-safe characters "
            "(letters, digits, - and _); make one with: python -c 'import secrets; print(secrets.token_urlsafe(16))'"
        )
    return token


def lan_address() -> str | None:
    """The address this machine uses to reach the LAN (no packet is sent), or None without a route."""
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.connect(("192.0.2.1", 9))  # TEST-NET-1: only the routing table is consulted
        return str(probe.getsockname()[0])
    except OSError:
        return None
    finally:
        probe.close()


@dataclass(frozen=True)
class Certificate:
    cert_path: Path
    key_path: Path
    #: SHA-256 of the DER certificate, colon-separated hex (what browsers show)
    fingerprint: str
    #: base64 SHA-256 of the public key (Chromium's --ignore-certificate-errors-spki-list pin)
    spki_sha256: str

    def ssl_context(self) -> ssl.SSLContext:
        context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
        context.minimum_version = ssl.TLSVersion.TLSv1_2
        context.load_cert_chain(self.cert_path, self.key_path)
        return context


def _names(host: str) -> tuple[list[str], list[str]]:
    """(DNS names, IP addresses) the certificate must cover for ``host``."""
    dns, ips = ["localhost", socket.gethostname()], ["127.0.0.1", "::1"]
    candidates = [host] if host not in ("", "0.0.0.0", "::") else []
    lan = lan_address()
    if lan:
        candidates.append(lan)
    for name in candidates:
        try:
            ipaddress.ip_address(name)
            ips.append(name)
        except ValueError:
            dns.append(name)
    return sorted(set(dns)), sorted(set(ips))


def _describe(cert_path: Path, key_path: Path) -> Certificate:
    from cryptography import x509
    from cryptography.hazmat.primitives import serialization

    cert = x509.load_pem_x509_certificate(cert_path.read_bytes())
    der = cert.public_bytes(serialization.Encoding.DER)
    digest = hashlib.sha256(der).hexdigest().upper()
    spki = cert.public_key().public_bytes(serialization.Encoding.DER, serialization.PublicFormat.SubjectPublicKeyInfo)
    return Certificate(
        cert_path,
        key_path,
        ":".join(digest[i : i + 2] for i in range(0, len(digest), 2)),
        base64.b64encode(hashlib.sha256(spki).digest()).decode("ascii"),
    )


def _covers(cert_path: Path, dns: list[str], ips: list[str]) -> bool:
    from cryptography import x509

    cert = x509.load_pem_x509_certificate(cert_path.read_bytes())
    if cert.not_valid_after_utc < datetime.datetime.now(datetime.UTC) + datetime.timedelta(days=1):
        return False
    try:
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except x509.ExtensionNotFound:
        return False
    have_ips = {str(a) for a in san.get_values_for_type(x509.IPAddress)}
    return set(ips) <= have_ips and set(dns) <= set(san.get_values_for_type(x509.DNSName))


def certificate(host: str, cert_dir: Path | None = None) -> Certificate:
    """The self-signed certificate for ``host`` in ``cert_dir``, generated when missing, expiring or not
    covering the host's current addresses."""
    cert_dir = Path(cert_dir) if cert_dir is not None else default_cert_dir()
    cert_path, key_path = cert_dir / CERT_NAME, cert_dir / KEY_NAME
    dns, ips = _names(host)
    try:
        if cert_path.exists() and key_path.exists() and _covers(cert_path, dns, ips):
            return _describe(cert_path, key_path)
        cert_dir.mkdir(parents=True, exist_ok=True)
        _generate(cert_path, key_path, dns, ips)
    except (OSError, ValueError) as err:
        raise SourceStartError(
            f"webxr: cannot create the TLS certificate in {cert_dir} ({err}); choose a writable --source.cert_dir"
        ) from err
    logger.info("webxr: generated a self-signed certificate for %s in %s", dns + ips, cert_dir)
    return _describe(cert_path, key_path)


def _generate(cert_path: Path, key_path: Path, dns: list[str], ips: list[str]) -> None:
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "uttg_collect WebXR (self-signed)")])
    now = datetime.datetime.now(datetime.UTC)
    san = [x509.DNSName(d) for d in dns] + [x509.IPAddress(ipaddress.ip_address(i)) for i in ips]
    cert = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=CERT_DAYS))
        .add_extension(x509.SubjectAlternativeName(san), critical=False)
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH]), critical=False)
        .sign(key, hashes.SHA256())
    )
    pem_key = key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )
    fd = os.open(key_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)  # the key is readable by its owner only
    with os.fdopen(fd, "wb") as f:
        f.write(pem_key)
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
