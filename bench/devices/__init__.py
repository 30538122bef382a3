"""Devices as procedures see them: capabilities (what an IMU, a magnetometer, a light sensor can do), the
parts registry (which chip is which capability, with its driver and emulated twin), and the one assembly
step that probes a unit's parts and hands a procedure typed devices.

Layering: this package depends only on ``drivers`` (and the base ``bench.errors``), so fixtures, the
framework and procedures may all use it.
"""
