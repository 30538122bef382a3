"""MPU-9250 register map and chip constants (RM-MPU-9250A-00, PS-MPU-9250A-01).

Shared by :mod:`drivers.mpu9250` and :mod:`drivers.emulated.mpu9250`, so the
driver and its emulated twin cannot disagree on an address or a bit.
"""

from __future__ import annotations

from drivers.registers import Field, Frame, Register, RegisterMap, Words, data_block

ADDRESS_AD0_LOW = 0x68
ADDRESS_AD0_HIGH = 0x69

WHO_AM_I_MPU9250 = 0x71
WHO_AM_I_MPU9255 = 0x73
KNOWN_WHO_AM_I = {0x70: "MPU-6500", 0x71: "MPU-9250", 0x73: "MPU-9255", 0x68: "MPU-6050"}

DATA_START = 0x3B  # ACCEL_XOUT_H; 14 bytes: accel x,y,z, temperature, gyro x,y,z (big-endian int16)
FIFO_DEPTH_BYTES = 512

ACCEL_RANGE_G_TO_FS_SEL = {2: 0, 4: 1, 8: 2, 16: 3}
ACCEL_SENSITIVITY_LSB_PER_G = {2: 16384.0, 4: 8192.0, 8: 4096.0, 16: 2048.0}
GYRO_RANGE_DPS_TO_FS_SEL = {250: 0, 500: 1, 1000: 2, 2000: 3}
GYRO_SENSITIVITY_LSB_PER_DPS = {250: 131.0, 500: 65.5, 1000: 32.8, 2000: 16.4}

TEMPERATURE_LSB_PER_C = 333.87
TEMPERATURE_OFFSET_C = 21.0

# Gyro/temperature DLPF (CONFIG.DLPF_CFG with FCHOICE_B = 0): 3-dB bandwidth in Hz and
# internal sample rate in Hz. SMPLRT_DIV applies only where the internal rate is 1 kHz.
GYRO_DLPF_BANDWIDTH_HZ = {0: 250.0, 1: 184.0, 2: 92.0, 3: 41.0, 4: 20.0, 5: 10.0, 6: 5.0, 7: 3600.0}
GYRO_DLPF_INTERNAL_RATE_HZ = {0: 8000.0, 1: 1000.0, 2: 1000.0, 3: 1000.0, 4: 1000.0,
                              5: 1000.0, 6: 1000.0, 7: 8000.0}
GYRO_FCHOICE_B_BANDWIDTH_HZ = {1: 8800.0, 2: 3600.0, 3: 8800.0}
# Accelerometer DLPF (ACCEL_CONFIG2.A_DLPF_CFG with accel_fchoice_b = 0): 3-dB bandwidth in Hz.
ACCEL_DLPF_BANDWIDTH_HZ = {0: 218.1, 1: 218.1, 2: 99.0, 3: 44.8, 4: 21.2, 5: 10.2, 6: 5.05, 7: 420.0}
ACCEL_FCHOICE_B_BANDWIDTH_HZ = 1046.0

MAP = RegisterMap(
    "MPU-9250",
    (
        Register("SELF_TEST_X_GYRO", 0x00, access="r"),
        Register("SELF_TEST_Y_GYRO", 0x01, access="r"),
        Register("SELF_TEST_Z_GYRO", 0x02, access="r"),
        Register("SELF_TEST_X_ACCEL", 0x0D, access="r"),
        Register("SELF_TEST_Y_ACCEL", 0x0E, access="r"),
        Register("SELF_TEST_Z_ACCEL", 0x0F, access="r"),
        *data_block("", 0x13, ("XG_OFFSET_H", "XG_OFFSET_L", "YG_OFFSET_H", "YG_OFFSET_L",
                               "ZG_OFFSET_H", "ZG_OFFSET_L"), access="rw"),
        Register("SMPLRT_DIV", 0x19, doc="sample rate = internal rate / (1 + value)"),
        Register("CONFIG", 0x1A, fields=(Field("FIFO_MODE", 6), Field("EXT_SYNC_SET", 3, 3),
                                          Field("DLPF_CFG", 0, 3))),
        Register("GYRO_CONFIG", 0x1B, fields=(Field("XGYRO_CTEN", 7), Field("YGYRO_CTEN", 6),
                                               Field("ZGYRO_CTEN", 5), Field("GYRO_FS_SEL", 3, 2),
                                               Field("FCHOICE_B", 0, 2))),
        Register("ACCEL_CONFIG", 0x1C, fields=(Field("AX_ST_EN", 7), Field("AY_ST_EN", 6),
                                                Field("AZ_ST_EN", 5), Field("ACCEL_FS_SEL", 3, 2))),
        Register("ACCEL_CONFIG2", 0x1D, fields=(Field("ACCEL_FCHOICE_B", 3), Field("A_DLPF_CFG", 0, 3))),
        Register("LP_ACCEL_ODR", 0x1E),
        Register("WOM_THR", 0x1F),
        Register("FIFO_EN", 0x23, fields=(Field("TEMP_OUT", 7), Field("GYRO_XOUT", 6),
                                           Field("GYRO_YOUT", 5), Field("GYRO_ZOUT", 4),
                                           Field("ACCEL", 3), Field("SLV2", 2), Field("SLV1", 1),
                                           Field("SLV0", 0))),
        Register("I2C_MST_CTRL", 0x24),
        Register("INT_PIN_CFG", 0x37, fields=(Field("ACTL", 7), Field("OPEN", 6),
                                               Field("LATCH_INT_EN", 5), Field("INT_ANYRD_2CLEAR", 4),
                                               Field("FSYNC_INT_MODE_EN", 2), Field("BYPASS_EN", 1))),
        Register("INT_ENABLE", 0x38, fields=(Field("WOM_EN", 6), Field("FIFO_OFLOW_EN", 4),
                                              Field("RAW_RDY_EN", 0))),
        Register("INT_STATUS", 0x3A, access="r", fields=(Field("WOM_INT", 6), Field("FIFO_OFLOW_INT", 4),
                                                          Field("FSYNC_INT", 3), Field("RAW_DATA_RDY_INT", 0)),
                 doc="cleared by reading it"),
        *data_block("", DATA_START, ("ACCEL_XOUT_H", "ACCEL_XOUT_L", "ACCEL_YOUT_H", "ACCEL_YOUT_L",
                                     "ACCEL_ZOUT_H", "ACCEL_ZOUT_L", "TEMP_OUT_H", "TEMP_OUT_L",
                                     "GYRO_XOUT_H", "GYRO_XOUT_L", "GYRO_YOUT_H", "GYRO_YOUT_L",
                                     "GYRO_ZOUT_H", "GYRO_ZOUT_L")),
        Register("SIGNAL_PATH_RESET", 0x68, access="w"),
        Register("MOT_DETECT_CTRL", 0x69),
        Register("USER_CTRL", 0x6A, fields=(Field("FIFO_EN", 6), Field("I2C_MST_EN", 5),
                                             Field("I2C_IF_DIS", 4), Field("FIFO_RST", 2),
                                             Field("I2C_MST_RST", 1), Field("SIG_COND_RST", 0)),
                 self_clearing=("FIFO_RST", "I2C_MST_RST", "SIG_COND_RST")),
        Register("PWR_MGMT_1", 0x6B, reset=0x01,
                 fields=(Field("H_RESET", 7), Field("SLEEP", 6), Field("CYCLE", 5),
                         Field("GYRO_STANDBY", 4), Field("PD_PTAT", 3), Field("CLKSEL", 0, 3)),
                 self_clearing=("H_RESET",)),
        Register("PWR_MGMT_2", 0x6C, fields=(Field("DIS_XA", 5), Field("DIS_YA", 4), Field("DIS_ZA", 3),
                                              Field("DIS_XG", 2), Field("DIS_YG", 1), Field("DIS_ZG", 0))),
        Register("FIFO_COUNTH", 0x72, access="r", doc="bits 12:8 of the byte count; read before L"),
        Register("FIFO_COUNTL", 0x73, access="r"),
        Register("FIFO_R_W", 0x74, doc="reading pops one byte per byte read; the pointer does not advance"),
        Register("WHO_AM_I", 0x75, reset=WHO_AM_I_MPU9250, access="r"),
    ),
    (
        Words("ACCEL", "ACCEL_XOUT_H", 3),  # x, y, z
        Words("TEMP", "TEMP_OUT_H"),
        Words("GYRO", "GYRO_XOUT_H", 3),  # x, y, z
        Frame("SAMPLE", ("ACCEL", "TEMP", "GYRO")),  # one 14-byte burst; also the FIFO's frame with every sensor on
        Words("FIFO_COUNT", "FIFO_COUNTH", signed=False, valid_bits=13),  # FIFO_COUNTH holds bits 12:8
    ),
)

FIFO_FRAME_BYTES = MAP.SAMPLE.length  # with FIFO_EN_ALL_SENSORS the FIFO holds the data burst's layout
FIFO_EN_ALL_SENSORS = MAP.FIFO_EN.compose(TEMP_OUT=1, GYRO_XOUT=1, GYRO_YOUT=1, GYRO_ZOUT=1, ACCEL=1)


def sample_rate_hz(config_dlpf_cfg: int, fchoice_b: int, smplrt_div: int) -> float:
    """Output data rate of the data registers and the FIFO for a given configuration."""
    if fchoice_b:
        return 32000.0
    internal = GYRO_DLPF_INTERNAL_RATE_HZ[config_dlpf_cfg]
    if internal == 1000.0:
        return internal / (1 + smplrt_div)
    return internal


def gyro_bandwidth_hz(config_dlpf_cfg: int, fchoice_b: int) -> float:
    if fchoice_b:
        return GYRO_FCHOICE_B_BANDWIDTH_HZ[fchoice_b]
    return GYRO_DLPF_BANDWIDTH_HZ[config_dlpf_cfg]


def accel_bandwidth_hz(a_dlpf_cfg: int, accel_fchoice_b: int) -> float:
    if accel_fchoice_b:
        return ACCEL_FCHOICE_B_BANDWIDTH_HZ
    return ACCEL_DLPF_BANDWIDTH_HZ[a_dlpf_cfg]


def temperature_c(counts):
    """TEMP_OUT counts to degrees Celsius (works on scalars and arrays)."""
    return counts / TEMPERATURE_LSB_PER_C + TEMPERATURE_OFFSET_C
