"""Finding MAVLink frames in received bytes, resynchronising after anything broken.

pymavlink's incremental parser drops every byte a false start marker
claimed, so garbage that happens to contain 0xFD or 0xFE can swallow the
valid frame behind it, and a truncated frame at the end of one datagram
swallows the start of the next. This scanner checks each candidate frame
whole (length, CRC, signature, via pymavlink's decoder) and on failure
moves on by one byte, to the next marker. A datagram holds whole frames,
so whatever is left over at its end is dropped; a stream (TCP) keeps it
for the next read.
"""

from __future__ import annotations

from .dialect import mavlink

_V1, _V2 = mavlink.PROTOCOL_MARKER_V1, mavlink.PROTOCOL_MARKER_V2
_SIGNATURE_LEN = mavlink.MAVLINK_SIGNATURE_BLOCK_LEN
MAX_BUFFER = 1 << 16  # bytes kept of a stream waiting for a frame's end


def _frame_length(buf: bytearray, i: int) -> int | None:
    """Bytes of the frame starting at buf[i] (a marker), or None if its header is not all here."""
    if buf[i] == _V2:
        if len(buf) - i < 3:
            return None
        return 10 + buf[i + 1] + 2 + (_SIGNATURE_LEN if buf[i + 2] & mavlink.MAVLINK_IFLAG_SIGNED else 0)
    if len(buf) - i < 2:
        return None
    return 6 + buf[i + 1] + 2


class FrameScanner:
    def __init__(self, decoder: mavlink.MAVLink):
        """decoder: a pymavlink MAVLink object, used for its decode() (and its signing state)."""
        self.decoder = decoder
        self._buf = bytearray()
        self.bad = 0  # candidate frames that failed

    def feed(self, data: bytes, datagram: bool) -> list[mavlink.MAVLink_message]:
        buf = self._buf
        buf += data
        out = []
        i = 0
        n = len(buf)
        while i < n:
            if buf[i] != _V1 and buf[i] != _V2:
                i += 1
                continue
            length = _frame_length(buf, i)
            if length is None or i + length > n:
                if datagram:  # a truncated frame: nothing more of it will come
                    self.bad += 1
                    i += 1
                    continue
                break
            frame = buf[i:i + length]
            if buf[i] == _V2 and buf[i + 2] & ~mavlink.MAVLINK_IFLAG_SIGNED:
                msg = None  # incompatibility flags we do not know: not a frame we may read
            else:
                try:
                    msg = self.decoder.decode(frame)
                except Exception:  # MAVError for CRC, length, signature; anything else from garbage too
                    msg = None
            if msg is None or isinstance(msg, mavlink.MAVLink_unknown):
                # An unknown id cannot be CRC-checked: it may be garbage, so it claims no bytes.
                if msg is None:
                    self.bad += 1
                i += 1
                continue
            out.append(msg)
            i += length
        del buf[:i if not datagram else n]
        if len(buf) > MAX_BUFFER:
            buf.clear()
        return out
