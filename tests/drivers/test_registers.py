"""The register-map machinery: names by attribute, typed multi-byte values, read-modify-write."""

import copy
import pickle

import numpy as np
import pytest

from drivers import ak8963_registers as ak
from drivers import mpu9250_registers as regs
from drivers import registers
from drivers import tcs34725_registers as tcs
from drivers.registers import Field, Frame, Register, RegisterMap, Words
from tests.conftest import load_vector


def test_field_encodes_and_decodes_its_bits_only():
    f = Field("GYRO_FS_SEL", 3, 2)
    assert f.mask == 0b11000
    assert f.encode(3) == 0b11000
    assert f.decode(0b11111111) == 3
    with pytest.raises(ValueError):
        f.encode(4)


def test_register_compose_sets_named_fields():
    reg = regs.MAP.PWR_MGMT_1
    assert reg.compose(H_RESET=1) == 0x80
    assert reg.compose(CLKSEL=1) == 0x01
    assert reg.decode(0x41) == {"H_RESET": 0, "SLEEP": 1, "CYCLE": 0, "GYRO_STANDBY": 0, "PD_PTAT": 0,
                                "CLKSEL": 1}


def test_map_rejects_duplicate_addresses():
    with pytest.raises(ValueError):
        RegisterMap("x", (Register("A", 0x10), Register("B", 0x10)))


def test_mpu9250_map_matches_the_datasheet_addresses():
    assert regs.MAP.WHO_AM_I.address == 0x75 and regs.MAP.WHO_AM_I.reset == 0x71
    assert regs.MAP.PWR_MGMT_1.address == 0x6B and regs.MAP.PWR_MGMT_1.reset == 0x01
    assert regs.MAP.at(0x3B).name == "ACCEL_XOUT_H" and regs.MAP.at(0x48).name == "GYRO_ZOUT_L"
    assert regs.MAP.FIFO_R_W.address == 0x74
    assert regs.sample_rate_hz(3, 0, 0) == 1000.0
    assert regs.sample_rate_hz(3, 0, 9) == 100.0
    assert regs.sample_rate_hz(0, 0, 9) == 8000.0  # divider ignored with the DLPF off


# -- names are attributes; a wrong one fails where it is written -------------------------------
def test_registers_and_fields_are_attributes_with_their_address_mask_and_shift():
    fs = regs.MAP.ACCEL_CONFIG.ACCEL_FS_SEL
    assert isinstance(fs, Field)
    assert (fs.address, fs.register, fs.shift, fs.width, fs.mask) == (0x1C, "ACCEL_CONFIG", 3, 2, 0b11000)
    assert regs.MAP.USER_CTRL.FIFO_EN is not regs.MAP.FIFO_EN  # a field and a register of the same name
    assert regs.MAP.USER_CTRL.FIFO_EN.address == 0x6A and regs.MAP.FIFO_EN.address == 0x23


def test_an_unknown_register_is_an_attribute_error_naming_the_chip_and_the_nearest_names():
    with pytest.raises(AttributeError) as info:
        regs.MAP.PWR_MGMT_X  # noqa: B018
    assert str(info.value) == ("the MPU-9250 register map has no register or value 'PWR_MGMT_X' "
                               "(did you mean PWR_MGMT_2 or PWR_MGMT_1?)")
    with pytest.raises(AttributeError, match="the AK8963 register map has no register or value 'CNTL'"):
        ak.MAP.CNTL  # noqa: B018


def test_an_unknown_field_is_an_attribute_error_naming_the_register():
    with pytest.raises(AttributeError) as info:
        regs.MAP.ACCEL_CONFIG.ACCEL_FS_SE  # noqa: B018
    assert str(info.value) == "register ACCEL_CONFIG has no field 'ACCEL_FS_SE' (did you mean ACCEL_FS_SEL?)"
    with pytest.raises(AttributeError, match="register PWR_MGMT_1 has no field 'HRESET'"):
        regs.MAP.PWR_MGMT_1.compose(HRESET=1)


def test_lookups_by_a_run_time_name_say_what_is_missing():
    assert regs.MAP["WHO_AM_I"] is regs.MAP.WHO_AM_I
    with pytest.raises(KeyError, match="no register 'WHO_AM_1'"):
        regs.MAP["WHO_AM_1"]
    with pytest.raises(KeyError):
        regs.MAP["SAMPLE"]  # a value, not a register


@pytest.mark.parametrize("build, why", [
    (lambda: RegisterMap("x", (Register("A", 1),), (Words("W", "B"),)), "starts at 'B', which is no register"),
    (lambda: RegisterMap("x", (Register("A", 1),), (Words("W", "A"),)), "runs past the registers"),
    (lambda: RegisterMap("x", (Register("A", 1), Register("B", 2)), (Words("A", "A"),)), "repeats the name A"),
    (lambda: RegisterMap("x", tuple(Register(f"R{i}", i) for i in range(5)),
                         (Words("P", "R0"), Words("Q", "R3"), Frame("F", ("P", "Q")))), "does not follow on"),
    (lambda: RegisterMap("x", tuple(Register(f"R{i}", i) for i in range(4)),
                         (Words("P", "R0"), Words("Q", "R2", byteorder="little"), Frame("F", ("P", "Q")))),
     "does not follow on"),
    (lambda: Register("A", 1, fields=(Field("X", 0, 2), Field("Y", 1))), "overlaps"),
    (lambda: Register("A", 1, fields=(Field("X", 7, 2),)), "leaves the byte"),
    (lambda: Register("A", 1, fields=(Field("X", 0),), self_clearing=("Y",)), "self-clearing field 'Y'"),
    (lambda: Register("a", 1), "not an upper-case identifier"),
    (lambda: Register("A", 1, fields=(Field("decode", 0),)), "not an upper-case identifier"),
    (lambda: Words("W", "A", signed=True, valid_bits=13), "a signed value uses all 16 bits"),
])
def test_a_map_that_contradicts_itself_fails_when_it_is_built(build, why):
    """Maps are built when their module is imported: a misspelt name in a map fails the import."""
    with pytest.raises(ValueError, match=why):
        build()


def test_registers_copy_and_pickle_with_their_fields():
    reg = regs.MAP.PWR_MGMT_1
    for twin in (copy.deepcopy(reg), pickle.loads(pickle.dumps(reg))):
        assert twin == reg and twin.CLKSEL == reg.CLKSEL


def test_unnamed_bits_are_the_datasheets_reserved_bits():
    assert regs.MAP.INT_STATUS.unnamed_bits == 0xA6  # bits 7, 5, 2, 1
    assert ak.MAP.ST1.unnamed_bits == 0xFC and ak.MAP.ST2.unnamed_bits == 0xE7


# -- typed multi-byte values: one place decodes --------------------------------------------------
def test_the_accel_triple_and_the_mag_triple_decode_as_the_datasheet_vectors_say():
    vec = load_vector("register_encodings.json")
    accel = vec["mpu9250"]["accel_counts_be"]
    assert regs.MAP.ACCEL.decode(bytes.fromhex(accel["bytes"])) == tuple(accel["counts"])
    assert regs.MAP.ACCEL.encode(accel["counts"]) == bytes.fromhex(accel["bytes"])
    mag = bytes.fromhex(vec["ak8963"]["bytes_hxl_to_st2"])
    assert ak.MAP.H.decode(mag[:6]) == tuple(vec["ak8963"]["raw_hx_hy_hz"])
    assert ak.MAP.ST2.BITM.decode(mag[6]) == 1 and ak.MAP.H.address == ak.MAP.HXL.address == 0x03
    assert ak.MAP.H.addresses.stop == ak.MAP.ST2.address  # ST2 follows HZH: a poll ends on it


def test_the_sample_frame_decodes_every_frame_of_a_burst():
    vec = load_vector("register_fields.json")["mpu9250_sample"]
    one = bytes.fromhex(vec["bytes"])
    sample = regs.MAP.SAMPLE
    assert (sample.address, sample.length, sample.width) == (0x3B, 14, 7)
    accel, temp, gyro = sample.decode(one * 3)
    assert accel.shape == (3, 3) and temp.shape == (3, 1) and gyro.shape == (3, 3)
    assert accel[2].tolist() == vec["accel"] and temp[1].tolist() == vec["temp"] and gyro[0].tolist() == vec["gyro"]
    assert regs.MAP.GYRO.decode(one[8:]) == tuple(vec["gyro"]) and regs.MAP.TEMP.decode(one[6:8]) == (1002,)
    packed = sample.pack(np.array([vec["accel"]]), np.array(vec["temp"]), np.array([vec["gyro"]]))
    assert packed[0].tobytes() == one
    assert list(sample.columns(regs.MAP.TEMP)) == [3] and list(sample.columns(regs.MAP.GYRO)) == [4, 5, 6]
    assert all(len(part) == 0 for part in sample.decode(b""))


@pytest.mark.parametrize("case", load_vector("register_fields.json")["mpu9250_fifo_count"],
                         ids=lambda c: c["bytes"])
def test_the_fifo_count_keeps_only_its_13_valid_bits(case):
    count = regs.MAP.FIFO_COUNT
    assert (count.address, count.length) == (0x72, 2)
    assert count.decode(bytes.fromhex(case["bytes"])) == (case["count"],)
    assert count.decode(count.encode((case["count"],))) == (case["count"],)


@pytest.mark.parametrize("case", load_vector("register_fields.json")["tcs34725_rgbc"], ids=lambda c: str(c["clear"]))
def test_the_tcs34725_channels_are_unsigned_little_endian(case):
    rgbc = tcs.MAP.RGBC
    assert (rgbc.address, rgbc.length) == (0x14, 8)
    values = (case["clear"], case["red"], case["green"], case["blue"])
    assert rgbc.decode(bytes.fromhex(case["bytes"])) == values
    assert rgbc.encode(values) == bytes.fromhex(case["bytes"])


def test_values_out_of_range_or_of_the_wrong_length_are_refused():
    with pytest.raises(ValueError, match="takes 3 values in -32768..32767"):
        regs.MAP.ACCEL.encode((0, 0, 32768))
    with pytest.raises(ValueError, match="in 0..65535"):
        tcs.MAP.RGBC.encode((0, 0, 0, -1))
    with pytest.raises(ValueError, match="in 0..8191"):
        regs.MAP.FIFO_COUNT.encode((8192,))
    with pytest.raises(ValueError, match="takes 6 bytes, not 5"):
        ak.MAP.H.decode(bytes(5))


def test_a_twin_reads_and_writes_values_in_its_register_file():
    image = bytearray(256)
    tcs.MAP.RGBC.set(image, (1200, 450, 420, 300))
    assert image[0x14:0x1C] == bytes.fromhex("b0 04 c2 01 a4 01 2c 01") and tcs.MAP.RGBC.get(image) == (1200, 450,
                                                                                                       420, 300)
    assert image[0x13] == 0 and image[0x1C] == 0  # nothing outside the value changed


# -- read-modify-write ---------------------------------------------------------------------------
@pytest.mark.parametrize("field", [regs.MAP.USER_CTRL.I2C_MST_EN, regs.MAP.CONFIG.DLPF_CFG,
                                   regs.MAP.GYRO_CONFIG.GYRO_FS_SEL, ak.MAP.CNTL1.MODE])
def test_apply_changes_the_field_and_leaves_every_other_bit(field):
    for before in range(256):
        for value in (0, field.limit):
            after = field.apply(before, value)
            assert field.decode(after) == value
            assert after & ~field.mask & 0xFF == before & ~field.mask & 0xFF


def test_set_on_a_register_file_is_a_read_modify_write():
    image = bytearray(256)
    image[0x6A] = 0b0110_0101  # FIFO_EN, I2C_MST_EN, FIFO_RST, SIG_COND_RST
    regs.MAP.USER_CTRL.I2C_MST_EN.set(image, 0)
    assert image[0x6A] == 0b0100_0101
    ak_image = bytearray(256)
    ak_image[0x0A] = 0x16  # 16-bit output, continuous 100 Hz
    ak.MAP.CNTL1.MODE.set(ak_image, ak.MODE_POWER_DOWN)
    assert ak_image[0x0A] == 0x10


class RegisterBus:
    """A register-pointer device as a plain dict, recording each transaction."""

    def __init__(self, held: dict[int, int]):
        self.held, self.log = dict(held), []

    def transfer(self, address, write, read_length=0):
        self.log.append((address, bytes(write), read_length))
        pointer, data = write[0], write[1:]
        for i, value in enumerate(data):
            self.held[pointer + i] = value
        return bytes(self.held.get(pointer + i, 0) for i in range(read_length))

    def close(self):
        pass


def test_update_on_a_bus_is_one_read_and_one_write_keeping_the_other_bits():
    bus = RegisterBus({0x6A: 0b0110_0000})  # FIFO_EN and I2C_MST_EN
    written = registers.update(bus, 0x68, regs.MAP.USER_CTRL.I2C_MST_EN, 0)
    assert written == 0b0100_0000 and bus.held[0x6A] == written
    assert bus.log == [(0x68, b"\x6a", 1), (0x68, b"\x6a\x40", 0)]
    with pytest.raises(ValueError, match="takes 0..1"):
        registers.update(bus, 0x68, regs.MAP.USER_CTRL.I2C_MST_EN, 2)


def test_read_value_reads_a_multi_byte_value_in_one_burst():
    bus = RegisterBus({0x72: 0xA1, 0x73: 0xF8})
    assert registers.read_value(bus, 0x68, regs.MAP.FIFO_COUNT) == (504,)
    assert bus.log == [(0x68, b"\x72", 2)]
