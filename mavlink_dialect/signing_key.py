"""The MAVLink 2 signing key file both ends read (tri-autopilot and tri-gcs --signing-key-file).

A 32-byte secret: 64 hex digits (whitespace ignored), or the 32 raw bytes. MAVProxy's
`signing setup PASSPHRASE` uses sha256(passphrase) as the key, so
`python -c "import hashlib; print(hashlib.sha256(b'PASSPHRASE').hexdigest())" > key.hex`
gives a file for the same key.
"""

from __future__ import annotations

from pathlib import Path

KEY_LEN = 32


class SigningKeyError(ValueError):
    pass


def load_key(path: str | Path) -> bytes:
    try:
        raw = Path(path).read_bytes()
    except OSError as e:
        raise SigningKeyError(f"signing key file {path}: {e.strerror or e}") from e
    text = b"".join(raw.split())
    if len(text) == 2 * KEY_LEN:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    if len(raw) == KEY_LEN:
        return raw
    raise SigningKeyError(f"signing key file {path}: expected {KEY_LEN} raw bytes or {2 * KEY_LEN} hex digits, "
                          f"got {len(raw)} bytes")
