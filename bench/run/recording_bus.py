"""An I2CBus wrapper that writes every transaction, and its outcome, to the run log.

It sits between the drivers and whatever transport the station uses, so the
log holds the byte-level truth of the run whatever the hardware was. A
transport that counts the replies its link garbled (``link_faults``, with
``last_link_fault`` describing the latest) gets each one logged as a
``link_fault`` event next to the transaction it spoilt, even when the
transport recovered by sending it again.
"""

from __future__ import annotations

import binascii
import json

from bench.log.later import later_writer
from bench.log.schema import BUS_TRANSACTION, PROCEDURE_EVENT
from drivers.i2c import (
    BusDisconnected,
    BusWrapper,
    I2CBus,
    I2CError,
    I2CNack,
    I2CTimeout,
    link_name,
    transfer_without_retry,
)

_B2A = binascii.b2a_base64
_OK_END = '","status":"ok"}'  # how a successful transaction's message ends, after its read's base64


def _b64(data: bytes) -> str:
    return _B2A(data, newline=False).decode("ascii")


class _Requests(dict):
    """The middle of the transaction message for each distinct request, ``(address, write, read_length)``:
    ``"bus":…,"address":…,"write":"<base64>","read_length":…,"read":"``. A driver makes the same few requests
    over and over (the FIFO's count and pop at every drain), so each is formatted once. At most ``MOST`` kept."""

    MOST = 4096

    def __init__(self, bus_json: str):
        super().__init__()
        self.bus_json = bus_json

    def __missing__(self, request: tuple[int, bytes, int]) -> str:
        if len(self) >= self.MOST:
            self.clear()
        address, write, read_length = request
        text = self[request] = (f'"bus":{self.bus_json},"address":{int(address)},"write":"{_b64(write)}",'
                                f'"read_length":{int(read_length)},"read":"')
        return text


class TransactionPayloads:
    """The JSON of /bus/transaction messages, encoded by hand (the hot path: one per transaction): the same bytes
    ``json.dumps(message, separators=(",", ":"))`` makes of the message of bench.log.schema. A successful
    transaction's end is one constant (``_OK_END``), and its read is encoded to base64 in place.

    A float's repr is the dearest part (0.4 us for an epoch time): a transaction that starts when the one
    before it ended (most do: a FIFO pop after its count, a reading after its multiplexer's select) reuses
    that end's text, the repr of an equal float (0.0 excepted: -0.0 equals it and reads otherwise). So the
    transactions of a bus go through one encoder, in order. Pickled (for a separate log writer process) it
    takes only the bus's name, and starts its caches afresh there."""

    def __init__(self, bus_name: str):
        self.bus_name = bus_name
        self._requests = _Requests(json.dumps(bus_name))
        self._end_s, self._end_text = None, ""  # the last transaction's end time and its repr

    def __getstate__(self) -> dict:
        return {"bus_name": self.bus_name}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["bus_name"])

    def encode(self, seq: int, t: float, end_s: float, address: int, write: bytes, read_length: int, data: bytes,
               status: str, error: str) -> bytes:
        end = _OK_END if status == "ok" and not error else f'","status":"{status}"' + (
            f',"error":{json.dumps(error)}}}' if error else "}")
        request = self._requests[address, write, read_length]
        read = _B2A(data, newline=False).decode("ascii") if data else ""
        start_text = self._end_text if t == self._end_s and t else repr(float(t))
        end_text = repr(end_s if type(end_s) is float else float(end_s))
        self._end_s, self._end_text = end_s, end_text
        return f'{{"seq":{seq:d},"time":{start_text},"end":{end_text},{request}{read}{end}'.encode()


class RecordingBus(BusWrapper):
    def __init__(self, bus: I2CBus, log, clock, name: str):
        super().__init__(bus)
        self.log = log
        self.clock = clock
        self.name = name
        handle_of, self._write = later_writer(log)
        self._payloads = handle_of(TransactionPayloads(name))
        self.transactions = 0
        self._counts_faults = hasattr(bus, "link_faults")  # a transport that counts them has it from its start

    def transfer(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        return self._transfer(self.inner.transfer, address, write, read_length)

    def transfer_without_retry(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        """The transport's own no-retry path when it has one (a Bus Pirate would otherwise repeat it)."""
        return self._transfer(transfer_without_retry(self.inner), address, write, read_length)

    def _transfer(self, send, address: int, write: bytes, read_length: int) -> bytes:
        t = self.clock.now()
        seq = self.transactions
        self.transactions += 1
        faults = self.inner.link_faults if self._counts_faults else None  # None: a transport that does not count them
        try:
            data = send(address, write, read_length)
        except I2CError as exc:
            status = ("nack" if isinstance(exc, I2CNack) else "timeout" if isinstance(exc, I2CTimeout)
                      else "disconnected" if isinstance(exc, BusDisconnected) else "error")
            self._record(seq, t, address, write, read_length, b"", status, str(exc))
            self._link_faults(seq, address, faults)
            raise
        # _record's message, written out (every transaction comes this way)
        self._write(BUS_TRANSACTION, t, self._payloads,
                    (seq, t, self.clock.now(), address, write if type(write) is bytes else bytes(write), read_length,
                     data if type(data) is bytes else bytes(data), "ok", ""))
        if faults is not None:
            self._link_faults(seq, address, faults)
        return data

    def _link_faults(self, seq: int, address: int, before) -> None:
        """Log the replies the transport's link garbled during transaction ``seq``, if it counts them."""
        now = getattr(self.inner, "link_faults", 0)
        if not isinstance(now, int) or not isinstance(before, int) or now <= before:
            return
        detail = str(getattr(self.inner, "last_link_fault", ""))
        self.log.write(PROCEDURE_EVENT, {
            "time": self.clock.now(), "step": "", "event": "link_fault", "level": "warning",
            "message": f"{link_name(self.inner)} garbled {now - before} repl{'y' if now - before == 1 else 'ies'} "
                       f"during transaction {seq} with 0x{address:02x} ({detail}); it resynchronised",
            "fields": {"reason": "link_fault", "evidence": detail, "transaction": seq, "link_faults": now}})

    def _record(self, seq, t, address, write, read_length, data, status, error) -> None:
        """One /bus/transaction message (its JSON made by :class:`TransactionPayloads`), ended now."""
        write = write if type(write) is bytes else bytes(write)  # (a bytearray, a memoryview: as the bytes they hold)
        data = data if type(data) is bytes else bytes(data)
        self._write(BUS_TRANSACTION, t, self._payloads,
                    (seq, t, self.clock.now(), address, write, read_length, data, status, error))
