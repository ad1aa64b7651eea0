"""MAVLink FTP, not implemented: every request is refused at once.

The FTP capability bit is not set, so QGC and MAVSDK never ask; MAVProxy
tries anyway (parameters by FTP). A NAK lets it fall back to the parameter
protocol at once instead of after its timeouts. The payload layout is the
FTP header: seq u16, session u8, opcode u8, size u8, req_opcode u8,
burst_complete u8, padding u8, offset u32, then data.
"""

from __future__ import annotations

import struct

from .dialect import mavlink

OP_OPEN_FILE_RO = 4
OP_NAK = 129
ERR_UNKNOWN_COMMAND = 7
ERR_FILE_NOT_FOUND = 10
_HEADER = struct.Struct("<HBBBBBBI")
PAYLOAD_LEN = 251


def refusal(msg):
    """The NAK answering a FILE_TRANSFER_PROTOCOL request (None for a malformed one)."""
    payload = bytes(msg.payload)
    if len(payload) < _HEADER.size:
        return None
    seq, session, opcode, _, _, _, _, _ = _HEADER.unpack_from(payload)
    if opcode == OP_NAK:
        return None
    error = ERR_FILE_NOT_FOUND if opcode == OP_OPEN_FILE_RO else ERR_UNKNOWN_COMMAND
    reply = _HEADER.pack((seq + 1) & 0xFFFF, session, OP_NAK, 1, opcode, 0, 0, 0) + bytes([error])
    return mavlink.MAVLink_file_transfer_protocol_message(
        0, msg.get_srcSystem(), msg.get_srcComponent(), list(reply.ljust(PAYLOAD_LEN, b"\0")))
