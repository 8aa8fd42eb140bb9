"""The present block: a servo's present position and present load read as ONE contiguous byte range.

Why one read. Feetech (SCS/STS) and Dynamixel Protocol 1.0 status packets carry an ID, an error byte
and data -- never the instruction or the address they answer -- and on those models present position
and present load are both 2 bytes. Read as two transactions, a reply that comes after its request
gave up (and after the settle that follows) can be taken for the answer to the other read: a load
logged as a fresh position. Read as one block, every present-value read of the drive has the
block's length, and a reply of any other length is skipped (``serialport.collect_replies`` checks
the data length of every status packet), so a late reply of another register can never be decoded
as this one, however late it comes. A late reply to the SAME block (an earlier cycle's) is the one
case the length cannot tell apart: see ``Bus.read_present``.

The blocks of the models in ``servo_models`` (addresses from the public control tables cited there):

    X series (P2)    present current @126 (2), velocity @128 (4), position @132 (4)  -> 126..135, 10 bytes
    AX-12A (P1)      present position @36 (2), speed @38 (2), load @40 (2)          ->  36..41,   6 bytes
    STS3215, SCS0009 present position @56 (2), speed @58 (2), load @60 (2)          ->  56..61,   6 bytes

The block runs from the lower of the two registers to the end of the higher; what lies between
(the present velocity/speed) is read and not decoded. A model without a load register reads its
position alone as its block (``load`` is None). A model whose load lies more than ``MAX_SPAN``
bytes from its position would get a position-only block, and its loads would not be read in the
drive at all rather than read apart (no model the project defines is like that).

Decoding is pure: ``PresentBlock.split`` takes the block's raw value (the bytes as one integer in
the model's byte order, as a bus hook returns it) and gives the signed position and load, each with
its register's own sign convention (two's complement on X series, sign-magnitude bit 15 / bit 10 on
Feetech, bit 10 direction on AX loads).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from bridge.servo_models import PerModel, Register, ServoModel, decode_all, decode_value

__all__ = ["MAX_SPAN", "PresentBlock", "PresentRead", "present_block"]

MAX_SPAN = 32  # bytes: a block longer than this is not read (no model needs more than 10)


@dataclass(frozen=True)
class PresentBlock:
    """Where a model's present position (and load) lie inside one read.

    register: the block as one read-only item (address, length) -- what goes on the wire.
    position / load: the model's own registers (load None when the block carries no load).
    byte_order: the model's.
    """

    register: Register
    position: Register
    load: Register | None
    byte_order: str

    @property
    def address(self) -> int:
        return self.register.address

    @property
    def length(self) -> int:
        return self.register.size

    def _shift(self, reg: Register) -> int:
        """Where ``reg`` lies in the block's raw value: its lowest bit (the block read as one integer
        in the model's byte order, so an item at byte offset k is 8k bits up in little-endian and
        8 (length - k - size) in big-endian)."""
        start = reg.address - self.register.address
        byte = start if self.byte_order == "little" else self.register.size - start - reg.size
        return 8 * byte

    @cached_property
    def _cuts(self) -> tuple[int, int, int, int, int]:
        """(block limit, position shift, position mask, load shift, load mask): ``split``'s arithmetic,
        worked out once (a load mask of 0: no load)."""
        pos, load = self.position, self.load
        return (
            1 << (8 * self.register.size),
            self._shift(pos),
            (1 << (8 * pos.size)) - 1,
            0 if load is None else self._shift(load),
            0 if load is None else (1 << (8 * load.size)) - 1,
        )

    def split_all(self, raws: list[int]) -> tuple[list[int], list[int] | None]:
        """``split`` of several raw values at once: (positions, loads or None when the block carries
        no load), the same arithmetic without a call per value."""
        limit, ps, pm, ls, lm = self._cuts
        if not all(0 <= r < limit for r in raws):
            bad = next(r for r in raws if not 0 <= r < limit)
            raise OverflowError(f"{bad} does not fit the {self.register.size}-byte present block")
        positions = decode_all(self.position, [(r >> ps) & pm for r in raws])
        if self.load is None:
            return positions, None
        return positions, decode_all(self.load, [(r >> ls) & lm for r in raws])

    def split(self, raw: int) -> tuple[int, int | None]:
        """The block's raw value -> (present position, present load or None), signed."""
        limit, ps, pm, ls, lm = self._cuts
        if not 0 <= raw < limit:
            raise OverflowError(f"{raw} does not fit the {self.register.size}-byte present block")
        load = None if self.load is None else decode_value(self.load, (raw >> ls) & lm)
        return decode_value(self.position, (raw >> ps) & pm), load


@dataclass(frozen=True, eq=False)  # arrays inside: compare the fields, not the reads
class PresentRead:
    """One read of present blocks as arrays, in the order of ``ids`` (``Bus.read_present_arrays``).

    positions: (n,) int64 ticks, signed; 0 where the read failed (never an old value).
    loads: (n,) int64 raw load units, signed; 0 where ``load_ok`` is False.
    ok: (n,) bool: the position came from this read (fresh).
    load_ok: (n,) bool: the load did (``ok``, and the model's block carries a load).
    times: (n,) float: ``clock()`` when each fresh answer arrived; NaN where the read failed.
    attempts: (n,) int: the tries each servo took (or were spent before giving up).
    faults: {id: fault names ("overload, overheating")} of the servos whose status reported a
        hardware fault with their answer (a fresh value can carry a fault).
    errors: {id: why} of the servos whose read failed.
    """

    ids: tuple[int, ...]
    positions: np.ndarray
    loads: np.ndarray
    ok: np.ndarray
    load_ok: np.ndarray
    times: np.ndarray
    attempts: np.ndarray
    faults: Mapping[int, str]
    errors: Mapping[int, str]


def present_block(model: ServoModel) -> PresentBlock:
    """The present block of ``model`` (see the module docstring); computed once per model record."""
    return _BLOCKS(model)


def _block_of(model: ServoModel) -> PresentBlock:
    position = model.reg("present_position")
    load = model.reg(model.load_register) if model.load_register else None
    regs = (position,) if load is None else (position, load)
    start = min(r.address for r in regs)
    end = max(r.address + r.size for r in regs)
    if end - start > MAX_SPAN:  # too far apart for one read: position only, loads not read
        start, end, load = position.address, position.address + position.size, None
    return PresentBlock(Register(start, end - start, access="r"), position, load, model.byte_order)


_BLOCKS: PerModel[PresentBlock] = PerModel(_block_of)
