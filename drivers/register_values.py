"""Values that span several registers: 16-bit words (an int16 triple, a 13-bit count) and frames of them.

Declared in a chip's :class:`~drivers.registers.RegisterMap`, which fills in their
addresses and checks them against its registers. The one place their bytes are
decoded and encoded: the driver decodes what it read off the bus, the twin encodes
what it holds (and reads and writes them in its register file, a bytearray indexed
by address).
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, MutableSequence, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

BYTE_MASK = 0xFF  # registers are 8 bits wide
WORD_BYTES = 2  # a Words value is 16 bits


def check_name(name: str, what: str) -> None:
    """Names become attributes: upper-case identifiers, so they never hide a method (``address``, ``decode``)."""
    if not (name.isidentifier() and name == name.upper() and not name.startswith("_")):
        raise ValueError(f"{what} name {name!r} is not an upper-case identifier")


@dataclass(frozen=True)
class Words:
    """``count`` 16-bit values in consecutive registers from register ``first``: one multi-byte field.

    ``byteorder`` is ``"big"`` (high byte at the lower address, the MPU-9250) or
    ``"little"`` (the AK8963, the TCS34725). An unsigned value may have fewer
    ``valid_bits`` (FIFO_COUNTH holds only bits 12:8 of the count): the rest read as
    anything and are masked off. ``address`` is filled in by the map.
    """

    name: str
    first: str
    count: int = 1
    byteorder: str = "big"
    signed: bool = True
    valid_bits: int = 16
    address: int | None = None

    def __post_init__(self) -> None:
        check_name(self.name, "value")
        if self.byteorder not in ("big", "little") or self.count < 1 or not 1 <= self.valid_bits <= 16:
            raise ValueError(f"value {self.name}: byte order big or little, one word or more, 1..16 valid bits")
        if self.signed and self.valid_bits != 16:
            raise ValueError(f"value {self.name}: a signed value uses all 16 bits")

    @cached_property
    def length(self) -> int:
        """Bytes on the bus."""
        return WORD_BYTES * self.count

    @cached_property
    def addresses(self) -> range:
        if self.address is None:
            raise ValueError(f"value {self.name} belongs to no map")
        return range(self.address, self.address + self.length)

    @cached_property
    def dtype(self) -> np.dtype:
        return np.dtype(("<" if self.byteorder == "little" else ">") + ("i2" if self.signed else "u2"))

    @cached_property
    def valid_mask(self) -> int:
        return (1 << self.valid_bits) - 1

    @cached_property
    def _struct(self) -> struct.Struct:
        """The ``count`` words as one struct (a magnetometer poll or a light reading decodes one per transaction:
        one unpack instead of a word at a time)."""
        return struct.Struct(("<" if self.byteorder == "little" else ">") + ("h" if self.signed else "H") * self.count)

    def decode(self, data: bytes | Sequence[int]) -> tuple[int, ...]:
        """The ``count`` values in ``data`` (``length`` bytes as read from the first register on)."""
        if type(data) is not bytes:
            data = bytes(data)
        if len(data) != self.length:
            raise ValueError(f"value {self.name} takes {self.length} bytes, not {len(data)}")
        words = self._struct.unpack(data)
        if self.signed or self.valid_bits == 16:
            return words
        mask = self.valid_mask
        return tuple([w & mask for w in words])  # (a list made first: quicker than a generator's tuple)

    def encode(self, values: Iterable[int]) -> bytes:
        """The bytes the chip holds for ``values``, in register order."""
        values = [int(v) for v in values]
        low, high = (-(1 << 15), (1 << 15) - 1) if self.signed else (0, self.valid_mask)
        if len(values) != self.count or any(not low <= v <= high for v in values):
            raise ValueError(f"value {self.name} takes {self.count} values in {low}..{high}, not {values}")
        return self._struct.pack(*values)

    # -- on a twin's register file ------------------------------------------------------
    def get(self, image: Sequence[int]) -> tuple[int, ...]:
        start = self.addresses.start
        return self.decode(bytes(image[start:start + self.length]))

    def set(self, image: MutableSequence[int], values: Iterable[int]) -> None:
        start = self.addresses.start
        image[start:start + self.length] = self.encode(values)


@dataclass(frozen=True)
class Frame:
    """Consecutive :class:`Words` read in one burst: the MPU-9250's sample, which is also its FIFO frame.

    Decoding works on many frames at once (a FIFO drain) with numpy; ``parts`` names the
    words in register order and is resolved by the map, which checks that they are contiguous.
    """

    name: str
    parts: tuple[str, ...]
    words: tuple[Words, ...] = ()

    @property
    def address(self) -> int:
        return self.words[0].addresses.start

    @cached_property
    def length(self) -> int:
        return sum(w.length for w in self.words)

    @cached_property
    def width(self) -> int:
        """Words per frame."""
        return sum(w.count for w in self.words)

    @cached_property
    def dtype(self) -> np.dtype:
        return self.words[0].dtype

    @cached_property
    def _spans(self) -> tuple[range, ...]:
        """Each part's columns in a frame of words, in order."""
        stops = np.cumsum([w.count for w in self.words]).tolist()
        return tuple(range(stop - w.count, stop) for stop, w in zip(stops, self.words, strict=True))

    def columns(self, part: Words) -> range:
        """Where ``part``'s words sit in a decoded or packed frame."""
        for w, span in zip(self.words, self._spans, strict=True):
            if w == part:
                return span
        raise ValueError(f"{part.name} is not part of frame {self.name}")

    def decode(self, data: bytes) -> tuple[np.ndarray, ...]:
        """One int64 array of shape (n, count) per part, for the n whole frames in ``data``."""
        frames = np.frombuffer(data, dtype=self.dtype).reshape(-1, self.width).astype(np.int64)
        return tuple(frames[:, span.start:span.stop] for span in self._spans)

    def pack(self, *parts: np.ndarray) -> np.ndarray:
        """Frames as the chip holds them, shape (n, width) in its word format (a row's ``.tobytes()`` is the burst).

        One array per part, in the frame's order: shape (n, count), or (n,) for a one-word part, with
        integral values already within range (a fractional one is truncated).
        """
        if len(parts) != len(self.words):
            raise ValueError(f"frame {self.name} has {len(self.words)} parts, not {len(parts)}")
        frames = np.empty((len(parts[0]), self.width), dtype=np.int64)
        for part, span in zip(parts, self._spans, strict=True):
            frames[:, span.start:span.stop] = np.asarray(part).reshape(-1, len(span))
        return frames.astype(self.dtype)
