"""Every serial port is opened for the bench alone; a held one is busy, a bad name is one sentence."""

import os
import tty

import pytest
import serial

from drivers.i2c import BusDisconnected
from drivers.serial_port import PortUnavailable, open_exclusive
from drivers.transports.buspirate import BusPirateI2C


@pytest.fixture
def pty_path():
    master, slave = os.openpty()
    tty.setraw(slave)
    yield os.ttyname(slave)
    os.close(slave)
    os.close(master)


def test_a_port_is_opened_exclusively(pty_path):
    port = open_exclusive(pty_path, timeout=0.1)
    try:
        with pytest.raises(serial.SerialException):
            serial.serial_for_url(pty_path, exclusive=True)  # another program is now kept out
    finally:
        port.close()


def test_a_port_another_program_holds_is_busy(pty_path):
    holder = serial.serial_for_url(pty_path, exclusive=True)
    try:
        with pytest.raises(PortUnavailable) as info:
            open_exclusive(pty_path)
        assert info.value.busy
    finally:
        holder.close()


def test_a_malformed_port_url_is_one_sentence_not_an_internal_error():
    # before: pyserial's ValueError escaped the Bus Pirate's open
    with pytest.raises(BusDisconnected, match="the Bus Pirate port bogus://x cannot be opened .*check the cable"):
        BusPirateI2C.open("bogus://x")
