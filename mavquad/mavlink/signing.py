"""MAVLink 2 message signing (pymavlink's implementation), set up from a `--signing-key`.

The key is 32 bytes: given as 64 hex digits, or as a passphrase hashed with
SHA-256 (what MAVProxy's `signing setup PASSPHRASE` does, so the same words
work on both ends). With a key, every outgoing frame is signed and incoming
frames that are unsigned or wrongly signed are rejected by the parser before
anything handles them.
"""

from __future__ import annotations

import hashlib
import re
import time

# Signing timestamps count 10 us units since 2015-01-01 00:00:00 UTC.
_SIGNING_EPOCH = 1420070400


def signing_key(text: str) -> bytes:
    """`--signing-key` text -> the 32-byte secret; ValueError for an empty one."""
    text = text.strip()
    if not text:
        raise ValueError("signing key must not be empty")
    if re.fullmatch(r"[0-9a-fA-F]{64}", text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode()).digest()


def enable(mav, key: bytes, link_id: int = 0) -> None:
    """Sign outgoing frames of the pymavlink MAVLink object `mav` and accept only signed incoming ones."""
    mav.signing.secret_key = key
    mav.signing.link_id = link_id
    mav.signing.sign_outgoing = True
    mav.signing.allow_unsigned_callback = None
    mav.signing.timestamp = max(mav.signing.timestamp, int((time.time() - _SIGNING_EPOCH) * 1e5))
