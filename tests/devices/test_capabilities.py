"""The drivers satisfy the capability protocols structurally, and the protocols hold what procedures call."""

import pytest

from bench.devices import capabilities as cap
from bench.devices.parts import PARTS
from bench.run.clock import VirtualClock
from drivers.ak8963 import AK8963
from drivers.emulated.bus import EmulatedI2CBus
from drivers.mpu9250 import MPU9250
from drivers.tca9548a import TCA9548A
from drivers.tcs34725 import TCS34725
from tests.devices import lis3mdl_chip as chip


@pytest.fixture
def bus():
    return EmulatedI2CBus(VirtualClock(0.0))


def test_each_driver_is_its_capability(bus):
    clock = VirtualClock(0.0)
    assert isinstance(MPU9250(bus, clock), cap.Imu)
    assert isinstance(AK8963(bus, clock), cap.Magnetometer)
    assert isinstance(TCS34725(bus, clock), cap.LightSensor)
    mux = TCA9548A(bus)
    assert isinstance(mux, cap.Multiplexer) and isinstance(mux.channel(3), cap.MuxChannel)
    assert isinstance(chip.LIS3MDL(bus, clock), cap.Magnetometer)


def test_a_driver_missing_a_method_is_not_the_capability(bus):
    class HalfAnImu:
        address = 0x68

        def probe(self):
            raise NotImplementedError

    assert not isinstance(HalfAnImu(), cap.Imu) and isinstance(HalfAnImu(), cap.Identified)
    assert not isinstance(AK8963(bus, VirtualClock(0.0)), cap.Imu)


def test_every_registered_part_s_driver_is_of_its_capability(bus):
    clock = VirtualClock(0.0)
    for part in PARTS.values():
        if part.capability is cap.LightSensor:
            device = part.driver(bus, clock, where="face +X")
        elif part.capability is cap.Imu:
            device = part.driver(bus, clock, 0x68)
        else:
            device = part.driver(bus, clock)
        assert isinstance(device, part.capability), part.name
