"""The router: frames in from every link, parsed per peer; messages out, encoded once.

Each peer (a UDP source address, a TCP connection) has its own frame
scanner, so a truncated frame from one cannot swallow bytes of another.
Garbage, bad CRCs, truncated frames and (with signing) unsigned or wrongly
signed frames are counted and dropped there.
Outgoing messages are packed once by one encoder (system id, component 1)
and the same bytes go to one peer (a reply) or to every link (a broadcast).
Both directions are written to the tlog when there is one.
"""

from __future__ import annotations

import select
from dataclasses import dataclass

from . import signing
from .dialect import MAV_COMP_ID_AUTOPILOT1, mavlink
from .framing import FrameScanner
from .tlog import TlogWriter
from .transport import Link

MAX_PEERS_PER_LINK = 16  # scanners kept per link; the least recently heard peer is forgotten first


@dataclass(frozen=True, slots=True)
class Origin:
    """Where a message came from: the link and the peer on it; replies go back there."""

    link: Link
    peer: object


class Router:
    def __init__(self, links: list[Link], system_id: int, signing_key: bytes | None = None,
                 tlog: TlogWriter | None = None):
        self.links = links
        self.system_id = system_id
        self.signing_key = signing_key
        self.tlog = tlog
        self.encoder = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=MAV_COMP_ID_AUTOPILOT1)
        if signing_key is not None:
            signing.enable(self.encoder, signing_key)
        self._scanners: dict[Link, dict[object, FrameScanner]] = {link: {} for link in links}
        self.bad_frames = 0  # garbage, bad CRC, bad or missing signature
        self.sent = 0
        self.received = 0

    # -- in -----------------------------------------------------------------------------------
    def poll(self, timeout: float) -> list[tuple[mavlink.MAVLink_message, Origin]]:
        """Wait up to `timeout` s for input on any link; every message that arrived, in order."""
        owner = {s: link for link in self.links for s in link.sockets()}  # TCP clients come and go
        try:
            ready, _, _ = select.select(list(owner), [], [], max(0.0, timeout))
        except InterruptedError:
            return []
        out = []
        for sock in ready:
            link = owner[sock]
            for peer, data in link.receive(sock):
                out.extend((msg, Origin(link, peer)) for msg in self._parse(link, peer, data))
        return out

    def _parse(self, link: Link, peer: object, data: bytes) -> list[mavlink.MAVLink_message]:
        scanners = self._scanners.setdefault(link, {})
        scanner = scanners.pop(peer, None)
        if scanner is None:
            decoder = mavlink.MAVLink(None)
            if self.signing_key is not None:
                signing.enable(decoder, self.signing_key)
            scanner = FrameScanner(decoder)
            if len(scanners) >= MAX_PEERS_PER_LINK:
                scanners.pop(next(iter(scanners)))
        scanners[peer] = scanner  # most recently heard last
        bad = scanner.bad
        msgs = scanner.feed(data, datagram=not link.stream)
        self.bad_frames += scanner.bad - bad
        if self.tlog is not None:
            for msg in msgs:
                self.tlog.write(bytes(msg.get_msgbuf()))
        self.received += len(msgs)
        return msgs

    # -- out ----------------------------------------------------------------------------------
    def send(self, msg: mavlink.MAVLink_message, to: Origin | None = None) -> None:
        """To the origin of a request, or (None) to every link."""
        data = msg.pack(self.encoder)
        self.encoder.seq = (self.encoder.seq + 1) % 256
        self.sent += 1
        if self.tlog is not None:
            self.tlog.write(data)
        if to is not None:
            to.link.send(data, to.peer)
        else:
            for link in self.links:
                link.send(data)

    def close(self) -> None:
        for link in self.links:
            link.close()
