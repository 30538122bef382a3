"""The emulated MPU-9250's internal I2C master: slaves 0..4 on the auxiliary bus (RM-MPU-9250A-00 §4.12-4.18,
§4.25-4.30).

The master works on the twin's register file (a bytearray indexed by address) and is run by the twin once per
sample of its sample clock while USER_CTRL.I2C_MST_EN is set, at the sample's virtual time, so a device behind
it (the emulated AK8963) sees the transfers when the chip makes them. One cycle (§4.13, "the processing order
for the slaves is fixed"): slaves 0, 1, 2, 3, then 4, each skipped when disabled or, with its
I2C_MST_DELAY_CTRL.I2C_SLVx_DLY_EN set, on all but every (1 + I2C_SLV4_CTRL.I2C_MST_DLY)-th sample.

- Slaves 0..3 read I2C_SLVx_LENG bytes from register I2C_SLVx_REG (no register number with REG_DIS) into the
  EXT_SENS_DATA registers allocated to them (§4.25: in slave order from EXT_SENS_DATA_00, I2C_SLVx_LENG bytes
  each, at most 24 in all; an allocation is kept when its slave is disabled or NACKed, and made afresh when
  a slave it does not hold is enabled, after every slave was disabled, or on I2C_MST_RST). BYTE_SW swaps the
  bytes of each word pair, GRP chooses the pairs by the slave's register numbers: (even, odd) or (odd, even).
  A write sends I2C_SLVx_DO.
- Slave 4 makes one single-byte transfer per enable (§4.17): it writes I2C_SLV4_DO, or reads into I2C_SLV4_DI;
  then I2C_SLV4_EN is cleared and I2C_MST_STATUS.I2C_SLV4_DONE set.
- A device that does not acknowledge (or an address nobody has) sets the slave's NACK bit in I2C_MST_STATUS
  (§4.18), which a read of the register clears (the twin does that; the MPU-6000's map, RM-MPU-6000A-00 §4.13,
  says it in those words for the same register); its EXT_SENS_DATA keep their old bytes.

Choices where the register map says nothing: a write slave with I2C_SLVx_LENG > 1 sends its one DO byte once;
a NACKed slave 4 transfer is done all the same (I2C_SLV4_DONE with I2C_SLV4_NACK, I2C_SLV4_EN cleared).
The twin runs the cycles of a drain together (``run_cycles``): a cycle that would change nothing (the AK8963
has no new measurement, the master's registers are as the last cycle left them) is counted and not run, its
EXT_SENS_DATA the same bytes, so the chip's bytes stay exact at a fraction of the cost. Transfers take no
time and the master is alone on its bus, so I2C_MST_CLK, I2C_MST_P_NSR, MULT_MST_EN,
WAIT_FOR_ES and DELAY_ES_SHADOW are kept but change nothing, and I2C_LOST_ARB and PASS_THROUGH stay 0.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from collections.abc import MutableSequence, Sequence
from typing import Protocol

from drivers import mpu9250_registers as regs
from drivers.emulated.bus import DeviceNack

# -- every register and field used below, bound when the module is imported ---------------------------------
_SLAVES = regs.AUX_SLAVES  # slaves 0..3 in the order the master serves them
_SLV4_ADDR, _SLV4_CTRL = regs.MAP.I2C_SLV4_ADDR, regs.MAP.I2C_SLV4_CTRL
_SLV4_RNW, _SLV4_ID = _SLV4_ADDR.I2C_SLV4_RNW, _SLV4_ADDR.I2C_ID_4
_SLV4_EN, _SLV4_REG_DIS, _MST_DLY = _SLV4_CTRL.I2C_SLV4_EN, _SLV4_CTRL.I2C_SLV4_REG_DIS, _SLV4_CTRL.I2C_MST_DLY
_SLV4_REG_ADDRESS, _SLV4_DO_ADDRESS = regs.MAP.I2C_SLV4_REG.address, regs.MAP.I2C_SLV4_DO.address
_SLV4_DI_ADDRESS = regs.MAP.I2C_SLV4_DI.address
_SLV4_DLY_EN = regs.MAP.I2C_MST_DELAY_CTRL.I2C_SLV4_DLY_EN
_STATUS = regs.MAP.I2C_MST_STATUS
_SLV4_DONE, _SLV4_NACK = _STATUS.I2C_SLV4_DONE, _STATUS.I2C_SLV4_NACK
_EXT_START, _EXT_BYTES = regs.EXT_SENS_DATA_START, regs.EXT_SENS_DATA_BYTES
# what a cycle reads (I2C_MST_CTRL..I2C_SLV4_CTRL, I2C_SLV0_DO..I2C_MST_DELAY_CTRL) and what it only writes, by
# assignment or by setting bits, so that writing it twice is writing it once (I2C_SLV4_DI, I2C_MST_STATUS,
# EXT_SENS_DATA)
_CYCLE_INPUTS = (slice(regs.MAP.I2C_MST_CTRL.address, _SLV4_CTRL.address + 1),
                 slice(_SLAVES[0].do.address, regs.MAP.I2C_MST_DELAY_CTRL.address + 1))
_CYCLE_OUTPUTS = (slice(_SLV4_DI_ADDRESS, _STATUS.address + 1), slice(_EXT_START, _EXT_START + _EXT_BYTES))
_DELAYS = tuple(slave.dly_en for slave in _SLAVES) + (_SLV4_DLY_EN,)  # I2C_SLV0..4_DLY_EN
# the registers holding the slaves' FIFO enables, FIFO_EN and I2C_MST_CTRL (side by side)
_ENABLE_ADDRESSES = sorted({slave.fifo_en.register_address for slave in _SLAVES})
_FIFO_ENABLES = slice(_ENABLE_ADDRESSES[0], _ENABLE_ADDRESSES[-1] + 1)
# the two bits tested at every cycle, as (address, mask): I2C_MST_DLY's and I2C_SLV4_EN's (both in I2C_SLV4_CTRL)
_MST_DLY_ADDRESS, _MST_DLY_MASK = _MST_DLY.register_address, _MST_DLY.mask
_SLV4_EN_ADDRESS, _SLV4_EN_MASK = _SLV4_EN.register_address, _SLV4_EN.mask


class AuxiliaryDevice(Protocol):
    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        """One combined transaction at virtual time ``now``; raises DeviceNack to NACK."""


class QuietDevice(AuxiliaryDevice, Protocol):
    """A device that lets the master skip cycles that would change nothing (optional: without
    ``quiet_state`` the master runs every cycle in full)."""

    def quiet_state(self) -> tuple[object, float]:
        """(a value equal between two calls exactly when nothing of the device's state differs, the virtual
        time of its next change of its own, a measurement completing: inf for none)."""


def swap_word_pairs(data: bytes, first_register: int, odd_first: bool) -> bytes:
    """BYTE_SW: the high and low bytes of each word pair swapped, a pair being registers (even, odd) or, with
    GRP (``odd_first``), (odd, even); a byte whose partner was not transferred stays where it is."""
    out = bytearray(data)
    start = 0 if (first_register % 2 == 0) != odd_first else 1  # the first byte that opens a pair
    for i in range(start, len(out) - 1, 2):
        out[i], out[i + 1] = out[i + 1], out[i]
    return bytes(out)


class I2CMaster:
    """Slaves 0..4 of one MPU-9250, on ``registers`` (the twin's register file, shared, not copied)."""

    def __init__(self, registers: MutableSequence[int]):
        self.registers = registers
        self.devices: dict[int, AuxiliaryDevice] = {}
        self.reset()

    def attach(self, address: int, device: AuxiliaryDevice) -> None:
        """A device on the auxiliary bus at its 7-bit ``address``."""
        self.devices[address] = device

    def reset(self) -> None:
        """I2C_MST_RST or H_RESET: the cycle count restarts and EXT_SENS_DATA is allocated afresh."""
        self._cycle = 0  # samples the master has run; a delayed slave goes when it is a multiple of 1 + I2C_MST_DLY
        self._requested: dict[int, int] = {}  # slave number -> the length its allocation was made for
        self._requested_items: tuple = ()  # its items, for _inputs (set with it)
        self._allocation: dict[int, range] = {}  # slave number -> its EXT_SENS_DATA offsets
        self._repeating: tuple | None = None  # (inputs, outputs) where a cycle changes nothing (see run_cycles)
        self._planned: tuple | None = None  # (the slaves' registers, their transfers): see _plan
        self._offsets: tuple | None = None  # (the FIFO enables, the allocation, fifo_offsets()): see there

    def skip(self, cycles: int) -> None:
        """Samples that went by without their transfers (a long idle): the delay count keeps step."""
        self._cycle += cycles

    # -- a run of samples ------------------------------------------------------------------------------
    def run_cycles(self, times: Sequence[float]) -> list[bytes]:
        """One cycle at each of ``times`` (rising, virtual s); EXT_SENS_DATA after each.

        A cycle that leaves what it reads as it was (its registers, the devices) repeats itself in the next
        cycle, which then changes nothing at all (what the cycle writes it writes the same again); so each
        cycle that starts where such a one left, before a device changes by itself (its next measurement),
        is counted, not run, and gives the same EXT_SENS_DATA. That is most samples at 1 kHz with the
        AK8963 at 100 Hz: two cycles run in full per measurement, the one that reads it and the one that
        reads its ST1 cleared. A cycle run in full is handed the registers' part of what it reads, which
        its plan is keyed on (see _plan)."""
        out: list[bytes] = []
        i, n = 0, len(times)
        inputs = self._inputs()
        repeating = inputs is not None and self._repeating == (inputs[0], self._outputs())
        while i < n:
            if repeating:
                j = bisect_left(times, inputs[1], i)  # the cycles before the next change: nothing to do
                out.extend([self.ext_sens_data()] * (j - i))
                self._cycle += j - i
                i = j
                if i == n:
                    break
            self.run(times[i], None if inputs is None else inputs[0][0])
            i += 1
            out.append(self.ext_sens_data())
            after = self._inputs()
            if inputs is not None and after is not None and after[0] == inputs[0]:
                self._repeating = (inputs[0], self._outputs())
                repeating = True  # what the test would find: the next cycle starts where this one left
            else:
                repeating = after is not None and self._repeating == (after[0], self._outputs())
            inputs = after
        return out

    def _inputs(self) -> tuple[tuple, float] | None:
        """(all a cycle reads: its registers, the allocation, every device's state; the time a device next
        changes by itself), or None when a cycle may differ from the one before without that changing (a
        delayed slave, which goes by the cycle count; a device that cannot say its state)."""
        r = self.registers
        if r[_MST_DLY_ADDRESS] & _MST_DLY_MASK and any(delayed.get(r) for delayed in _DELAYS):
            return None
        state: list[object] = [bytes(r[_CYCLE_INPUTS[0]] + r[_CYCLE_INPUTS[1]]), self._requested_items]
        until = math.inf
        for device in self.devices.values():
            quiet_state = getattr(device, "quiet_state", None)  # optional (QuietDevice)
            if quiet_state is None:
                return None
            device_state, device_until = quiet_state()
            state.append(device_state)
            if device_until < until:
                until = device_until
        return tuple(state), until

    def _outputs(self) -> bytes:
        r = self.registers
        return bytes(r[_CYCLE_OUTPUTS[0]] + r[_CYCLE_OUTPUTS[1]])

    # -- one sample -----------------------------------------------------------------------------------
    def run(self, now: float, key: bytes | None = None) -> None:
        """One cycle of transfers at the sample's virtual time ``now``; ``key``: the registers a cycle reads
        (``_plan``), when the caller has them as they stand."""
        r = self.registers
        due_delayed = self._cycle % (1 + _MST_DLY.get(r)) == 0
        self._cycle += 1
        for slave, delayed, address, write, length, swap in self._plan(key):
            if due_delayed or not delayed:
                self._serve(slave, address, write, length, swap, now)
        if r[_SLV4_EN_ADDRESS] & _SLV4_EN_MASK and (due_delayed or not _SLV4_DLY_EN.get(r)):
            self._serve_slave4(now)

    def _plan(self, key: bytes | None = None) -> list[tuple]:
        """Slaves 0..3's transfers as their registers set them (with the EXT_SENS_DATA allocation made): per
        enabled slave (slave, delayed, address, bytes written, bytes read (0 for a write), (first register,
        GRP) when BYTE_SW swaps). Worked out again only when those registers change (a cycle reads them, never
        writes them) or the master is reset: the same transfers, without a dozen fields decoded per cycle."""
        r = self.registers
        if key is None:
            key = bytes(r[_CYCLE_INPUTS[0]] + r[_CYCLE_INPUTS[1]])
        if self._planned is not None and self._planned[0] == key:
            return self._planned[1]
        self._allocate()  # what it makes depends on these registers alone, and a second call changes nothing
        plan = []
        for slave in _SLAVES:
            if not (slave.en.get(r) and slave.leng.get(r)):
                continue
            register = r[slave.reg.address]
            prefix = b"" if slave.reg_dis.get(r) else bytes([register])
            if slave.rnw.get(r):
                swap = (register, bool(slave.grp.get(r))) if slave.byte_sw.get(r) else None
                plan.append((slave, bool(slave.dly_en.get(r)), slave.id.get(r), prefix, slave.leng.get(r), swap))
            else:
                plan.append((slave, bool(slave.dly_en.get(r)), slave.id.get(r), prefix + bytes([r[slave.do.address]]),
                             0, None))
        self._planned = (key, plan)
        return plan

    def _allocate(self) -> None:
        """EXT_SENS_DATA for the enabled read slaves, in slave order (§4.25). The allocation stays while any
        slave is enabled, so a slave disabled (or NACKed) keeps its registers and the others do not move; it
        is made afresh when a slave is enabled (or changes its length) that it does not hold, or after every
        slave was disabled."""
        r = self.registers
        if not any(s.en.get(r) for s in _SLAVES):
            self._requested, self._requested_items, self._allocation = {}, (), {}
            return
        wanted = {s.number: s.leng.get(r) for s in _SLAVES if s.en.get(r) and s.rnw.get(r) and s.leng.get(r)}
        if wanted.items() <= self._requested.items():
            return
        self._requested, self._requested_items, self._allocation, at = wanted, tuple(wanted.items()), {}, 0
        for number, length in wanted.items():  # a total beyond 24 bytes is lost (§4.25)
            stop = min(at + length, _EXT_BYTES)
            self._allocation[number] = range(at, stop)
            at = stop

    def _transfer(self, address: int, write: bytes, read_length: int, now: float) -> bytes | None:
        """The transaction on the auxiliary bus, or None when nobody acknowledged it."""
        device = self.devices.get(address)
        if device is None:
            return None
        try:
            return device.transaction(write, read_length, now)
        except DeviceNack:
            return None

    def _serve(self, slave: regs.AuxSlave, address: int, write: bytes, length: int, swap: tuple | None,
               now: float) -> None:
        """One slave's transfer of the plan: a write (``length`` 0) sends ``write``; a read puts the bytes in the
        slave's EXT_SENS_DATA; a NACK sets its bit in I2C_MST_STATUS."""
        data = self._transfer(address, write, length, now)
        if data is None:
            slave.nack.set(self.registers, 1)
            return
        if not length:
            return
        if swap is not None:
            data = swap_word_pairs(data, swap[0], odd_first=swap[1])
        place = self._allocation.get(slave.number, range(0))
        start = _EXT_START + place.start
        self.registers[start:start + len(place)] = data[:len(place)]

    def _serve_slave4(self, now: float) -> None:
        r = self.registers
        prefix = b"" if _SLV4_REG_DIS.get(r) else bytes([r[_SLV4_REG_ADDRESS]])
        if _SLV4_RNW.get(r):
            data = self._transfer(_SLV4_ID.get(r), prefix, 1, now)
            if data is not None:
                r[_SLV4_DI_ADDRESS] = data[0]
        else:
            data = self._transfer(_SLV4_ID.get(r), prefix + bytes([r[_SLV4_DO_ADDRESS]]), 0, now)
        if data is None:
            _SLV4_NACK.set(r, 1)
        _SLV4_EN.set(r, 0)
        _SLV4_DONE.set(r, 1)

    # -- what the FIFO takes ----------------------------------------------------------------------------
    def fifo_offsets(self) -> tuple[int, ...]:
        """The EXT_SENS_DATA offsets whose bytes go into the FIFO after the sensor data, in register order:
        those of each slave whose FIFO enable is set (FIFO_EN.SLV_0..2, I2C_MST_CTRL.SLV_3_FIFO_EN). Asked at
        every drain: worked out again only when those two registers or the allocation (a new dict each time
        it is made, never changed after) are not what they were."""
        r = self.registers
        key = bytes(r[_FIFO_ENABLES])
        known = self._offsets
        if known is not None and known[0] == key and known[1] is self._allocation:
            return known[2]
        offsets = self._work_out_fifo_offsets()
        self._offsets = (key, self._allocation, offsets)
        return offsets

    def _work_out_fifo_offsets(self) -> tuple[int, ...]:
        r = self.registers
        offsets: list[int] = []
        for slave in _SLAVES:
            if slave.fifo_en.get(r) and slave.number in self._allocation:
                offsets.extend(self._allocation[slave.number])
        return tuple(sorted(offsets))

    def ext_sens_data(self) -> bytes:
        return bytes(self.registers[_EXT_START:_EXT_START + _EXT_BYTES])
