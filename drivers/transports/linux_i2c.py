"""Linux i2c-dev (``/dev/i2c-N``) through the I2C_RDWR ioctl, which smbus2 wraps.

One :meth:`transfer` is one I2C_RDWR call holding a write message and a read
message, so the kernel issues a repeated start between them: a true combined
transaction with no 32-byte SMBus block limit. Kernel errors map to the
bench's typed errors: ENXIO/EREMOTEIO/EIO (no acknowledge) to I2CNack,
ETIMEDOUT/EAGAIN (bus stuck or arbitration lost) to I2CTimeout, ENODEV/EBADF
(adapter gone) to BusDisconnected.

Station keys (``transport = "linux-i2c"``): ``port``, the i2c-dev device.
"""

from __future__ import annotations

import errno
import os
from dataclasses import dataclass

from smbus2 import SMBus, i2c_msg

from drivers.i2c import BusDisconnected, I2CError, I2CNack, I2CTimeout, check_address
from drivers.transports import ConfigTable

MAX_TRANSFER_BYTES = 8192  # the kernel's limit per I2C_RDWR message
_NACK = {errno.ENXIO, errno.EREMOTEIO, errno.EIO}
_TIMEOUT = {errno.ETIMEDOUT, errno.EAGAIN}
_GONE = {errno.ENODEV, errno.EBADF, errno.ESHUTDOWN}


@dataclass(frozen=True)
class LinuxI2CSettings:
    port: str  # the i2c-dev device, /dev/i2c-N
    emulated = False

    @property
    def where(self) -> str:
        return self.port

    def open(self) -> LinuxI2CBus:
        return LinuxI2CBus(self.port)


class LinuxI2CBus:
    max_read_bytes = MAX_TRANSFER_BYTES

    @classmethod
    def from_config(cls, table: ConfigTable) -> LinuxI2CSettings:
        return LinuxI2CSettings(table.string("port", required=True))

    def __init__(self, device: str = "/dev/i2c-1", smbus: SMBus | None = None):
        """Open ``device``; tests pass ``smbus``, an SMBus whose ioctl layer they stand in for."""
        self.device = device
        if smbus is not None:
            self.smbus = smbus
            return
        try:
            self.smbus = SMBus(device)
        except FileNotFoundError:
            raise BusDisconnected(f"{device} does not exist: check the adapter is plugged in and the "
                                  "i2c-dev module is loaded (modprobe i2c-dev)") from None
        except PermissionError:
            raise BusDisconnected(f"{device} cannot be opened (permission denied): add the user to the "
                                  "i2c group or run as root") from None
        except OSError as exc:
            raise BusDisconnected(f"{device} cannot be opened ({os.strerror(exc.errno or 0)})") from None

    def transfer(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        check_address(address)
        messages = []
        if write or not read_length:
            messages.append(i2c_msg.write(address, bytes(write)))
        reader = None
        if read_length:
            reader = i2c_msg.read(address, read_length)
            messages.append(reader)
        try:
            self.smbus.i2c_rdwr(*messages)
        except OSError as exc:
            raise self._error(exc, address) from None
        return bytes(reader) if reader is not None else b""

    def _error(self, exc: OSError, address: int) -> I2CError:
        what = os.strerror(exc.errno) if exc.errno else str(exc)
        if exc.errno in _NACK:
            return I2CNack(f"no acknowledge from 0x{address:02x} on {self.device} ({what})", address)
        if exc.errno in _TIMEOUT:
            return I2CTimeout(f"{self.device} timed out talking to 0x{address:02x} ({what})", address)
        if exc.errno in _GONE:
            return BusDisconnected(f"{self.device} went away while talking to 0x{address:02x} ({what}): "
                                   "check the adapter", address)
        return I2CError(f"{self.device}: transaction with 0x{address:02x} failed ({what})", address)

    def close(self) -> None:
        self.smbus.close()
