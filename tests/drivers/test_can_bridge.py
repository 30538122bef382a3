"""The CAN–I2C bridge: the protocol's worked example, python-can's virtual bus, slcan on a pty."""

import os
import threading

import can
import numpy as np
import pytest

from bench.run.clock import VirtualClock
from drivers import can_bridge_protocol as p
from drivers.emulated.bus import EmulatedI2CBus
from drivers.emulated.can_bridge_node import CanBridgeNode, SlcanAdapter, attach_to_python_can
from drivers.emulated.mpu9250 import EmulatedMPU9250
from drivers.emulated.pty_server import PtyEndpoint
from drivers.i2c import BusDisconnected, I2CNack
from drivers.mpu9250 import MPU9250, ImuConfig
from drivers.transports.can_bridge import CanBridgeI2C
from fixtures.profile import parse_profile
from fixtures.world import EmulatedWorld


def emulated_bus():
    clock = VirtualClock(0.0)
    bus = EmulatedI2CBus(clock)
    bus.attach(0x68, EmulatedMPU9250(EmulatedWorld(), parse_profile({}, "t").imu, np.random.default_rng(0)))
    return clock, bus


def test_the_node_answers_the_documented_example_frame_for_frame():
    _, bus = emulated_bus()
    node = CanBridgeNode(bus, 16)
    assert node.handle(0x610, bytes.fromhex("0107680100010001")) == []
    assert node.handle(0x610, bytes.fromhex("02070075")) == [bytes.fromhex("8107000100"), bytes.fromhex("82070071")]


def test_the_node_reports_nacks_and_bad_requests():
    _, bus = emulated_bus()
    node = CanBridgeNode(bus, 16)
    assert node.handle(0x610, p.transaction_frame(9, 0x51, 0, 1)) == [p.status_frame(9, p.NACK_ADDRESS)]
    assert node.handle(0x610, p.transaction_frame(9, 0x68, 2000, 0)) == [p.status_frame(9, p.BAD_REQUEST)]
    node.handle(0x610, p.transaction_frame(10, 0x68, 7, 0))
    assert node.handle(0x610, bytes([p.WRITE_DATA, 10, 3, 1, 2])) == [p.status_frame(10, p.BAD_REQUEST)]
    assert node.handle(0x611, bytes([p.PING, 1])) == []  # another node's request


@pytest.fixture
def virtual_pair():
    _, i2c = emulated_bus()
    channel = f"bench-test-{os.getpid()}-{threading.get_ident()}"
    node_bus = can.Bus(interface="virtual", channel=channel)
    host_bus = can.Bus(interface="virtual", channel=channel)
    notifier = attach_to_python_can(CanBridgeNode(i2c, 16), node_bus)
    yield host_bus, i2c
    notifier.stop()
    node_bus.shutdown()
    host_bus.shutdown()


def test_the_mpu9250_through_the_bridge_on_a_virtual_can_bus(virtual_pair):
    host_bus, i2c = virtual_pair
    bridge = CanBridgeI2C(host_bus, 16, owns_bus=False)
    assert bridge.max_read_bytes == 1024
    imu = MPU9250(bridge, i2c.clock)
    assert imu.probe().part == "MPU-9250"
    imu.reset()
    imu.configure(ImuConfig())
    imu.start_fifo()
    i2c.clock.sleep(0.03)
    fifo = imu.read_fifo()  # a multi-frame read: ~30 frames of 14 bytes in 5-byte CAN frames
    assert len(fifo.counts) >= 29 and np.all(fifo.counts.accel[:, 2] == 16384)
    with pytest.raises(I2CNack):
        bridge.transfer(0x51, b"\x00", 1)


def test_no_node_on_the_bus_is_one_sentence():
    bus = can.Bus(interface="virtual", channel=f"empty-{os.getpid()}")
    try:
        with pytest.raises(BusDisconnected, match="did not answer a PING: check the node ID"):
            CanBridgeI2C(bus, 16, owns_bus=False)
    finally:
        bus.shutdown()


def test_python_cans_own_slcan_interface_talks_to_the_emulated_adapter_on_a_pty():
    _, i2c = emulated_bus()
    endpoint = PtyEndpoint("slcan", SlcanAdapter(CanBridgeNode(i2c, 16)).feed)
    stop = threading.Event()

    def serve():
        import select
        while not stop.is_set():
            ready, _, _ = select.select([endpoint], [], [], 0.05)
            if ready:
                endpoint.service()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        bridge = CanBridgeI2C.open("slcan", endpoint.path, 500_000, 16, sleep_after_open=0)
        imu = MPU9250(bridge, i2c.clock)
        assert imu.probe().part == "MPU-9250"
        assert bridge.transfer(0x68, b"\x6b", 1) == b"\x01"
        bridge.close()
    finally:
        stop.set()
        thread.join(2)
        endpoint.close()


def test_an_interface_that_cannot_be_opened_is_one_sentence():
    with pytest.raises(BusDisconnected, match="cannot be opened"):
        CanBridgeI2C.open("slcan", "/dev/does-not-exist", 500_000, 16, sleep_after_open=0)
