"""Fault injection on the emulated side: NACKs at random, a unit that stops answering, garbled replies.

:class:`FaultyBus` wraps an :class:`~drivers.emulated.bus.EmulatedI2CBus` and
is one itself, so it can stand wherever the emulated bus stands (behind a Bus
Pirate, a CAN bridge node, or in-process). :class:`ReplyGarbler` drops or
corrupts bytes of a serial device's replies: the one rule both byte paths to
an emulated device (a pseudo-terminal, an in-process serial link) apply, so a
seed garbles the same bytes on either.
"""

from __future__ import annotations

import random

from drivers.i2c import BusWrapper, I2CNack

CORRUPTION_MASK = 0x5A  # a corrupted byte has these bits flipped: never the byte itself, often a valid-looking one


class FaultyBus(BusWrapper):
    def __init__(self, bus, nack_rate: float = 0.0, stop_after_s: float | None = None, seed: int = 0):
        super().__init__(bus)
        self.nack_rate = nack_rate
        self.stop_at: float | None = None if stop_after_s is None else bus.clock.now() + stop_after_s
        self._rng = random.Random(seed)
        self.injected = 0

    @property
    def bus(self):
        """The emulated bus behind the faults."""
        return self.inner

    @property
    def clock(self):
        return self.inner.clock

    def stop_answering(self) -> None:
        self.stop_at = self.inner.clock.now()

    def _silent(self) -> bool:
        return self.stop_at is not None and self.inner.clock.now() >= self.stop_at

    def find(self, address: int):
        return None if self._silent() else self.inner.find(address)

    def transfer(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        if self._silent():
            raise I2CNack(f"no device acknowledged address 0x{address:02x} (the emulated unit stopped answering)",
                          address)
        if self.nack_rate and self._rng.random() < self.nack_rate:
            self.injected += 1
            raise I2CNack(f"device 0x{address:02x} did not acknowledge (injected fault)", address)
        return self.inner.transfer(address, write, read_length)

    def transfer_without_retry(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        return self.transfer(address, write, read_length)  # the emulated bus never retries: faults apply alike


class ReplyGarbler:
    """Each reply byte dropped with probability ``drop_rate``, else corrupted with ``corrupt_rate``.

    One draw per byte from a generator seeded with ``seed``, so a run with the
    same seed and the same traffic garbles the same bytes. ``faults`` counts
    the bytes dropped or corrupted so far.
    """

    def __init__(self, drop_rate: float = 0.0, corrupt_rate: float = 0.0, seed: int = 0):
        self.drop_rate = drop_rate
        self.corrupt_rate = corrupt_rate
        self._rng = random.Random(seed)
        self.faults = 0

    def __call__(self, reply: bytes) -> bytes:
        if not (self.drop_rate or self.corrupt_rate):
            return reply
        out = bytearray()
        for byte in reply:
            r = self._rng.random()
            if r < self.drop_rate:
                self.faults += 1
                continue
            if r < self.drop_rate + self.corrupt_rate:
                self.faults += 1
                byte ^= CORRUPTION_MASK
            out.append(byte)
        return bytes(out)
