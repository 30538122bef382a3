"""What the drivers check so that a link's corruption is never taken for the chip's answer: identities read
again before a chip is blamed, FIFO counts and status bytes the chip cannot give, the Bus Pirate's status
bytes; and that a clean link costs no extra transaction."""

import numpy as np
import pytest

from bench.run.clock import VirtualClock
from drivers.chip import DeviceIdentityError
from drivers.emulated.buspirate import EmulatedBusPirate
from drivers.emulated.serial_link import EmulatedSerialLink
from drivers.i2c import LinkFaultError, link_name
from drivers.mpu9250 import MPU9250, ImuConfig
from drivers.transports.buspirate import BusPirateI2C, BusPirateProtocolError
from tests.drivers.test_mpu9250_driver import make


class CorruptingBus:
    """Passes transactions through, XORing with 0x5A the first reply byte of the next ``times`` reads of
    ``register`` (what the pty server's --corrupt-rate does to a byte); counts every transaction."""

    link_name = "the Bus Pirate link on /dev/ttyUSB7"

    def __init__(self, bus, register, times=1):
        self.inner, self.register, self.times, self.log = bus, register, times, []
        self.max_read_bytes = 252

    def transfer(self, address, write, read_length=0):
        data = self.inner.transfer(address, write, read_length)
        self.log.append((bytes(write), read_length))
        if read_length and write[:1] == bytes([self.register]) and self.times > 0:
            self.times -= 1
            data = bytes([data[0] ^ 0x5A]) + data[1:]
        return data

    def close(self):
        pass


def test_a_who_am_i_corrupted_once_is_a_link_fault_naming_the_link():
    _, bus, _ = make()
    corrupting = CorruptingBus(bus, 0x75)
    with pytest.raises(LinkFaultError, match=r"^the Bus Pirate link on /dev/ttyUSB7 corrupted the identity of the "
                                             r"device at 0x68 \(WHO_AM_I\) \(read 5 times: 0x2b, 0x71, 0x71"):
        MPU9250(corrupting, VirtualClock(0.0)).probe()


def test_a_consistent_wrong_who_am_i_is_still_the_wrong_chip():
    _, bus, imu = make({"mpu9250": {"who_am_i": 0x70}})
    with pytest.raises(DeviceIdentityError, match="WHO_AM_I = 0x70 \\(an MPU-6500\\)"):
        imu.probe()


def test_a_right_identity_is_read_once():
    _, bus, _ = make()
    counting = CorruptingBus(bus, 0x75, times=0)
    assert MPU9250(counting, VirtualClock(0.0)).probe().part == "MPU-9250"
    assert counting.log == [(b"\x75", 1)]  # the transaction sequence of a clean link is unchanged


def test_a_light_sensor_id_corrupted_once_is_a_link_fault_not_a_missing_face():
    from drivers.tca9548a import TCA9548A
    from drivers.tcs34725 import TCS34725
    from tests.drivers.test_tcs34725 import make as make_faces

    clock, bus, _, _ = make_faces()
    mux = TCA9548A(CorruptingBus(bus, 0x80 | 0x20 | 0x12))  # the ID register, read with COMMAND | AUTO_INCREMENT
    with pytest.raises(LinkFaultError, match=r"corrupted the identity of the light sensor on face \+Z .*0x1e, 0x44"):
        TCS34725(mux.channel(4), clock, where="face +Z").probe()


def streaming(register, times=1):
    clock, bus, _ = make()
    corrupting = CorruptingBus(bus, register, times)
    imu = MPU9250(corrupting, clock)
    imu.reset()
    imu.configure(ImuConfig())
    imu.start_fifo()
    return clock, corrupting, imu


def test_a_fifo_count_beyond_the_fifo_s_depth_is_read_again():
    clock, corrupting, imu = streaming(0x72)  # FIFO_COUNTH 0x00 read as 0x5a: 23 000 bytes
    clock.sleep(0.015)
    read = imu.read_fifo()
    assert not read.overflowed and len(read.counts) >= 14
    assert np.all(read.counts.accel[:, 2] == 16384)  # real frames, not 0xFF filler from an empty FIFO


def test_an_int_status_with_reserved_bits_set_is_a_link_fault_not_an_overflow():
    clock, corrupting, imu = streaming(0x3A, times=0)
    clock.sleep(0.034)  # nearly full: the driver checks INT_STATUS
    corrupting.times = 1
    read = imu.read_fifo()
    assert read.overflowed and read.cause == "link" and "reserved bits" in read.detail


def test_a_fifo_that_really_overflowed_says_overflow():
    clock, _, imu = streaming(0x3A, times=0)
    clock.sleep(0.1)
    read = imu.read_fifo()
    assert read.overflowed and read.cause == "overflow"


def test_bus_pirate_status_bytes_garbled_twice_are_a_link_fault_naming_the_port():
    clock, bus, _ = make()

    class GarbleStatus:
        """Every reply to a write-then-read command has its status byte corrupted."""

        def __init__(self):
            self.link = EmulatedSerialLink(EmulatedBusPirate(bus))

        def __getattr__(self, name):
            return getattr(self.link, name)

        def write(self, data):
            n = self.link.write(data)
            if data[:1] == b"\x08" and self.link._out[:1] == b"\x01":
                self.link._out[0] ^= 0x5A
            return n

    bp = BusPirateI2C(GarbleStatus(), "Bus Pirate on /dev/ttyUSB7")
    with pytest.raises(BusPirateProtocolError) as info:
        bp.transfer(0x68, b"\x75", 1)
    assert isinstance(info.value, LinkFaultError) and bp.link_faults == 2
    assert str(info.value).startswith("the Bus Pirate link on /dev/ttyUSB7 garbled a transaction with 0x68 twice")
    assert "answered 0x5b" in str(info.value) and str(info.value).endswith("then run again")


def test_the_link_is_named_through_every_wrapper():
    from bench.run.recording_bus import RecordingBus
    from bench.run.retrying_bus import RetryingBus
    from drivers.tca9548a import TCA9548A

    clock, bus, _ = make()
    bp = BusPirateI2C(EmulatedSerialLink(EmulatedBusPirate(bus)), "Bus Pirate on /dev/ttyUSB3")
    wrapped = RetryingBus(RecordingBus(bp, None, clock, "buspirate:/dev/ttyUSB3"), clock)
    assert link_name(TCA9548A(wrapped).channel(2)) == "the Bus Pirate link on /dev/ttyUSB3"
    assert link_name(bus) == "the I2C link"
