"""The replay's stand-ins for the hardware and the technician: bus, clock and operator from a log.

The replay bus answers the drivers' transactions from the recording, in
order, and refuses anything else: when the drivers ask for something the
recording does not hold (a changed register sequence), the run stops as
ERROR naming the transaction, what was asked and what was recorded (unless the
recorded run was itself stopped there: then it ends ABORTED, as the recording did). The
run's clock follows the log: each replayed transaction sets it to the times
the recording gives, and waiting in between adds what is waited. The
technician's answers come from the log too.
"""

from __future__ import annotations

import base64
from typing import Any

from bench.errors import HardwareError, OperatorAbort
from bench.run.operator import Prompt
from drivers.i2c import DEFAULT_MAX_READ_BYTES, BusDisconnected, I2CError, I2CNack, I2CTimeout


class ReplayDivergence(HardwareError):
    """The drivers asked for a transaction the recording does not hold."""


class ReplayClock:
    """The run's clock in a replay.

    A wait ends no earlier than the recording's next transaction began (within
    a second): on a real-time recording the procedure decided what to do next
    at about that moment, late by the host's scheduling, and deciding at the
    same clock value is what makes it decide the same way.
    """

    is_virtual = True
    CATCH_UP_S = 1.0

    def __init__(self, start: float):
        self._now = start
        self.next_recorded = lambda: None  # the replay bus tells when its next transaction began

    def now(self) -> float:
        return self._now

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            target = self._now + seconds
            upcoming = self.next_recorded()
            if upcoming is not None and target < upcoming < target + self.CATCH_UP_S:
                target = upcoming
            self._now = target

    def advance(self, seconds: float) -> None:
        self.sleep(seconds)

    def follow(self, t: float) -> None:
        """The recording says it is ``t`` now (never backwards)."""
        self._now = max(self._now, t)


def _describe(address: int, write: bytes, read_length: int) -> str:
    return f"address 0x{address:02x}, write [{write.hex(' ') or 'nothing'}], read {read_length} bytes"


class RecordedStop:
    """Where the recorded run was stopped (Ctrl-C, a signal) during a step: that step's start and the cause.

    The recording ends that step with the few transactions the drivers' clean-up made (the FIFO switched off,
    say) where the replayed drivers, never stopped, ask for the next reading. Up to
    :attr:`CLEANUP_TRANSACTIONS` such recorded transactions at the end of the log are the stop, not a changed
    register sequence: the replay ends there as the recording did. Anything earlier, or a longer tail, is
    still a divergence.
    """

    CLEANUP_TRANSACTIONS = 32

    def __init__(self, step_started_s: float, cause: str):
        self.step_started_s = step_started_s
        self.cause = cause

    @classmethod
    def from_events(cls, events: list[dict[str, Any]]) -> RecordedStop | None:
        """The stop the events record (a step that ended ABORTED), or None for a run that was not stopped."""
        started = {}
        for e in events:
            if e["event"] == "step_started":
                started[e["step"]] = e["time"]
            elif e["event"] == "step_ended" and (e.get("fields") or {}).get("outcome") == "ABORTED":
                return cls(started.get(e["step"], e["time"]), str(e["message"]).removeprefix("aborted: "))
        return None

    def explains(self, transactions: list[dict[str, Any]], k: int) -> bool:
        """Whether a divergence at recorded transaction ``k`` is the recording's clean-up after the stop."""
        tail = transactions[k:]
        return len(tail) <= self.CLEANUP_TRANSACTIONS and all(t["time"] >= self.step_started_s for t in tail)


class ReplayBus:
    def __init__(self, transactions: list[dict[str, Any]], clock: ReplayClock,
                 max_read_bytes: int = DEFAULT_MAX_READ_BYTES, stop: RecordedStop | None = None):
        self.transactions = transactions
        self.clock = clock
        self.max_read_bytes = max_read_bytes
        self.stop = stop
        self.position = 0
        clock.next_recorded = self.next_start

    def _stopped_here(self, k: int) -> None:
        """End the replay as the recording ended, when the recorded run was stopped at this point."""
        if self.stop is not None and self.stop.explains(self.transactions, k):
            raise OperatorAbort(f"the recorded run was stopped here ({self.stop.cause}): the replay ends where "
                                "the recording does")

    def next_start(self) -> float | None:
        return self.transactions[self.position]["time"] if self.position < len(self.transactions) else None

    def transfer(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        k = self.position
        asked = _describe(address, bytes(write), read_length)
        if k >= len(self.transactions):
            self._stopped_here(k)
            raise ReplayDivergence(f"replay transaction {k}: the drivers asked for {asked}, but the recording ends "
                                   f"after {len(self.transactions)} transactions")
        rec = self.transactions[k]
        rec_write = base64.b64decode(rec["write"])
        if (rec["address"], rec_write, rec["read_length"]) != (address, bytes(write), read_length):
            self._stopped_here(k)
            raise ReplayDivergence(
                f"replay transaction {k}: the drivers asked for {asked}, but the recording holds "
                f"{_describe(rec['address'], rec_write, rec['read_length'])}: the drivers' register sequence has "
                "changed since the recording")
        self.position += 1
        self.clock.follow(rec["time"])
        self.clock.follow(rec.get("end", rec["time"]))
        status = rec["status"]
        if status == "ok":
            return base64.b64decode(rec["read"])
        error = {"nack": I2CNack, "timeout": I2CTimeout, "disconnected": BusDisconnected}.get(status, I2CError)
        raise error(rec.get("error") or f"recorded {status}", address)

    def close(self) -> None:
        pass


class ReplayOperator:
    """Gives the recorded answers, prompt by prompt; prints what a console operator would when given one."""

    def __init__(self, prompts: list[dict[str, Any]], console=None):
        self.answers = [p.get("answer") for p in prompts]
        self.console = console

    def say(self, text: str, level: str = "info") -> None:
        if self.console is not None:
            self.console.print(text, markup=False)

    def ask(self, prompt: Prompt) -> str:
        answer = self.answers.pop(0) if self.answers else prompt.default
        if answer is None:  # the recording's technician stopped here
            raise OperatorAbort("the recorded run was stopped at this prompt")
        return answer

    def status(self, text: str) -> None:
        pass

    def status_grid(self, grid) -> None:
        pass
