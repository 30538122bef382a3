"""What procedures use of each kind of device, as structural protocols (the labgrid way).

A driver satisfies a protocol by having the methods, without naming it: ``drivers.mpu9250.MPU9250`` is an
:class:`Imu`, ``drivers.ak8963.AK8963`` a :class:`Magnetometer`, ``drivers.tcs34725.TCS34725`` a
:class:`LightSensor`, ``drivers.tca9548a.TCA9548A`` a :class:`Multiplexer` whose channels are
:class:`MuxChannel`. Each protocol holds what the procedures call and no more, so a new chip of a kind
needs exactly these (``tests/devices/test_capabilities.py`` checks the drivers against them).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from drivers.chip import ChipIdentity
from drivers.mpu9250 import FifoRead, ImuConfig, ImuCounts


@runtime_checkable
class Identified(Protocol):
    """Any chip: it says what it is (reading its identity register, see drivers.chip.confirm_identity)."""

    address: int

    def probe(self) -> ChipIdentity: ...


@runtime_checkable
class Imu(Identified, Protocol):
    """An accelerometer/gyroscope streaming accel, gyro and die temperature through its FIFO.

    ``config`` is the measurement set-up last configured (ranges, filters, output rate in Hz); ``written``
    the configuration registers as written (name → value), which ``read_back_config`` must return; ``bus``
    the link it speaks on (named in link-fault sentences).
    """

    bus: object
    config: ImuConfig
    written: dict[str, int]
    fifo_frame_bytes: int  # one FIFO frame as the FIFO is set up (the I2C master's slave bytes included)

    def reset(self) -> None: ...

    def configure(self, config: ImuConfig) -> None: ...

    def read_back_config(self) -> dict[str, int]: ...

    def start_fifo(self) -> None: ...

    def stop_fifo(self) -> None: ...

    def read_fifo(self) -> FifoRead: ...

    def fifo_count_bytes(self) -> int: ...

    def accel_g(self, counts: ImuCounts) -> np.ndarray: ...  # (n, 3) g, nominal scale, sensor frame

    def gyro_dps(self, counts: ImuCounts) -> np.ndarray: ...  # (n, 3) °/s

    def temperature_c(self, counts: ImuCounts) -> np.ndarray: ...  # (n,) °C

    def physical(self, counts: ImuCounts) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...  # the three above at once


class MagneticReading(Protocol):
    """One magnetometer sample: the field in the accelerometer (body) frame, the chip's raw counts, its flags."""

    field_uT: np.ndarray  # (3,) µT, accelerometer frame
    raw_counts: tuple[int, int, int]  # as the chip reported them, on its own axes
    overflow: bool  # the field exceeded the range: the sample is invalid
    data_overrun: bool  # a measurement was skipped since the previous read
    garbled: str  # why the sample cannot be the chip's (the link corrupted it), "" when it can


@runtime_checkable
class Magnetometer(Identified, Protocol):
    """A magnetometer measuring continuously; ``read`` gives the newest sample, or None when none is new.

    Starting it (mode, rate, fuse-ROM values) is the part's own sequence: see ``Part.start`` in
    :mod:`bench.devices.parts`.
    """

    def read(self) -> MagneticReading | None: ...


@runtime_checkable
class LightSensor(Identified, Protocol):
    """An RGBC light sensor integrating at a setting (ATIME, gain), one-shot or back to back.

    ``start``/``collect`` are one integration (several sensors integrate together that way, see
    drivers.tcs34725.measure_together); ``read_continuous`` takes the latest result while it integrates
    back to back, due at ``ready_at`` (clock time).
    """

    atime: int
    gain: int

    def power_on(self) -> None: ...

    def configure(self, atime: int, gain: int) -> None: ...

    def start(self) -> None: ...

    @property
    def ready_at(self) -> float: ...

    def collect(self): ...  # drivers.tcs34725.RgbcReading

    def read_continuous(self): ...  # RgbcReading | None


@runtime_checkable
class MuxChannel(Protocol):
    """One downstream channel of a multiplexer: an I2C bus of its own (it selects itself before each transfer)."""

    number: int

    def describe(self) -> str: ...  # "mux 0x70 channel 3", for messages

    def transfer(self, address: int, write: bytes, read_length: int = 0) -> bytes: ...


@runtime_checkable
class Multiplexer(Protocol):
    """An I2C multiplexer: its channels, and a way to connect none of them."""

    address: int

    def channel(self, channel: int) -> MuxChannel: ...

    def select(self, channel: int | None) -> None: ...

    def read_control(self) -> int: ...
