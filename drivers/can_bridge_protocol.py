"""The CAN–I2C bridge protocol (docs/can_i2c_bridge.md): identifiers, opcodes and frame layouts.

Shared by the host transport and the emulated bridge node, so the two cannot
drift apart.
"""

from __future__ import annotations

REQUEST_BASE = 0x600
RESPONSE_BASE = 0x580
VERSION = 1
DATA_PER_FRAME = 5

TRANSACTION = 0x01
WRITE_DATA = 0x02
PING = 0x03
ABORT = 0x04
STATUS = 0x81
READ_DATA = 0x82
PONG = 0x83

FLAG_REPEATED_START = 0x01

OK = 0x00
NACK_ADDRESS = 0x01
NACK_DATA = 0x02
BUS_ERROR = 0x03
I2C_TIMEOUT = 0x04
BAD_REQUEST = 0x05
BUSY = 0x06
ABORTED = 0x07
STATUS_TEXT = {OK: "OK", NACK_ADDRESS: "address not acknowledged", NACK_DATA: "data byte not acknowledged",
               BUS_ERROR: "bus error or arbitration lost", I2C_TIMEOUT: "I2C timeout (SCL held low)",
               BAD_REQUEST: "bad request", BUSY: "busy", ABORTED: "aborted"}


def request_id(node_id: int) -> int:
    return REQUEST_BASE + node_id


def response_id(node_id: int) -> int:
    return RESPONSE_BASE + node_id


def transaction_frame(tag: int, address: int, write_length: int, read_length: int,
                      flags: int = FLAG_REPEATED_START) -> bytes:
    return bytes([TRANSACTION, tag, address]) + write_length.to_bytes(2, "little") + \
        read_length.to_bytes(2, "little") + bytes([flags])


def data_frames(opcode: int, tag: int, data: bytes) -> list[bytes]:
    return [bytes([opcode, tag, seq & 0xFF]) + data[i:i + DATA_PER_FRAME]
            for seq, i in enumerate(range(0, len(data), DATA_PER_FRAME))]


def status_frame(tag: int, status: int, read_length: int = 0) -> bytes:
    return bytes([STATUS, tag, status]) + read_length.to_bytes(2, "little")
