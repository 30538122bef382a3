import pytest

from drivers import mpu9250_registers as regs
from drivers.registers import Field, Register, RegisterMap


def test_field_encodes_and_decodes_its_bits_only():
    f = Field("GYRO_FS_SEL", 3, 2)
    assert f.mask == 0b11000
    assert f.encode(3) == 0b11000
    assert f.decode(0b11111111) == 3
    with pytest.raises(ValueError):
        f.encode(4)


def test_register_compose_sets_named_fields():
    reg = regs.MAP["PWR_MGMT_1"]
    assert reg.compose(H_RESET=1) == 0x80
    assert reg.compose(CLKSEL=1) == 0x01
    assert reg.decode(0x41) == {"H_RESET": 0, "SLEEP": 1, "CYCLE": 0, "GYRO_STANDBY": 0, "PD_PTAT": 0,
                                "CLKSEL": 1}


def test_map_rejects_duplicate_addresses():
    with pytest.raises(ValueError):
        RegisterMap("x", (Register("A", 0x10), Register("B", 0x10)))


def test_mpu9250_map_matches_the_datasheet_addresses():
    assert regs.MAP["WHO_AM_I"].address == 0x75 and regs.MAP["WHO_AM_I"].reset == 0x71
    assert regs.MAP["PWR_MGMT_1"].address == 0x6B and regs.MAP["PWR_MGMT_1"].reset == 0x01
    assert regs.MAP.at(0x3B).name == "ACCEL_XOUT_H" and regs.MAP.at(0x48).name == "GYRO_ZOUT_L"
    assert regs.MAP["FIFO_R_W"].address == 0x74
    assert regs.sample_rate_hz(3, 0, 0) == 1000.0
    assert regs.sample_rate_hz(3, 0, 9) == 100.0
    assert regs.sample_rate_hz(0, 0, 9) == 8000.0  # divider ignored with the DLPF off
