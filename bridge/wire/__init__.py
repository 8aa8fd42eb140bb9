"""Packet codecs for the servo wire protocols (Dynamixel 1.0/2.0, Feetech SCS/STS): pure functions.

- ``crc``: CRC-16 (Protocol 2.0) and the one-byte checksum (Protocol 1.0, Feetech).
- ``packets``: instruction codes and the decoded packet dataclasses.
- ``protocol2``: Dynamixel 2.0 framing, byte stuffing, stream parser, params of each instruction.
- ``protocol1``: the FF FF ID LEN framing of Dynamixel 1.0 and Feetech.
- ``sizes``: bytes per transaction and the wire-limited cycle rate (docs/protocols.md §5).
"""

from __future__ import annotations

from types import ModuleType


def codec_for(protocol: str) -> ModuleType:
    """The framing module of a bus protocol name (``dynamixel2`` -> protocol2, others -> protocol1)."""
    from . import protocol1, protocol2

    codecs = {
        "dynamixel2": protocol2,
        "dynamixel1": protocol1,
        "feetech-sts": protocol1,
        "feetech-scs": protocol1,
    }
    try:
        return codecs[protocol]
    except KeyError:
        raise ValueError(f"no wire codec for protocol {protocol!r}; known: {', '.join(codecs)}") from None
