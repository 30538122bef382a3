"""Opening a serial port (pyserial: any port name or URL) for this program alone.

Two programs on one serial port interleave their bytes: each sees the other's
replies as garbage. So every port the bench opens is opened exclusively
(pyserial's ``exclusive=True``, an advisory lock that every pyserial program and
most serial tools honour), and a port another program holds is reported as busy
rather than used.
"""

from __future__ import annotations

import errno

import serial


class PortUnavailable(Exception):
    """The port could not be opened; ``busy`` says whether another program holds it."""

    def __init__(self, text: str, busy: bool):
        super().__init__(text)
        self.busy = busy


def open_exclusive(url: str, **settings) -> serial.SerialBase:
    """The port, opened for this program alone, or :class:`PortUnavailable`."""
    try:
        return serial.serial_for_url(url, exclusive=True, **settings)
    except ValueError as exc:  # a URL handler that knows no exclusive access: nothing else can hold it
        if "exclusive" not in str(exc):
            raise PortUnavailable(str(exc), busy=False) from None
    except serial.SerialException as exc:
        raise PortUnavailable(str(exc), busy=_busy(exc)) from None
    try:
        return serial.serial_for_url(url, **settings)
    except (serial.SerialException, ValueError) as exc:
        raise PortUnavailable(str(exc), busy=isinstance(exc, serial.SerialException) and _busy(exc)) from None


def _busy(exc: serial.SerialException) -> bool:
    text = str(exc).lower()
    return (getattr(exc, "errno", None) in (errno.EBUSY, errno.EAGAIN) or "busy" in text or "lock" in text
            or "resource temporarily unavailable" in text)
