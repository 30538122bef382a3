"""The emulated sensors' noise: white rate noise, a flicker floor and a rate random walk, with a stated Allan deviation.

One sensor's noise on its three axes is the sum of

- **white noise** of Allan deviation σ(τ) = N/√τ (N the profile's noise density, in units/√Hz): standard normal
  draws at the output sample rate f_s, scaled by N·√f_s, through a one-pole low-pass of unity DC gain,
  y[n] = a·y[n−1] + (1 − a)·x[n] with a = (f_s − B)/(f_s + B) for the configured filter's bandwidth B < f_s
  (a = 0 when B ≥ f_s). Its two-sided spectral density at low frequency is N² whatever the DLPF does, and one
  sample's standard deviation is N·√min(B, f_s): the datasheet's "density · √bandwidth" (0.01 °/s/√Hz at 92 Hz
  is 0.1 °/s RMS) for every setting whose bandwidth is below the sample rate.
- **a flicker floor** 0.664·B (IEEE Std 952's bias instability B): a bank of first-order Gauss–Markov processes,
  correlation times 0.1 s to 10⁴ s two per decade, whose variances (:func:`flicker_bank`, least squares with
  non-negative weights) make the sum's Allan deviation flat: within 0.1 % of 0.664·B from τ = 1 s to 1000 s,
  within 20 % from 0.09 s to 4·10⁴ s (printed by ``benchmarks/noise_generation.py``).
- **a rate random walk** of Allan deviation K·√(τ/3): the sum of independent steps of K·√h.

The flicker and the random walk are slow: they are made on a grid of h = 10 ms of virtual time from the stream's
first sample and held between grid points. Everything is a function of the sample's index (white) or its time
(slow) alone: the draws of block k of either come from a generator seeded by (seed, stream, k), the white filter
runs over the blocks before it that its memory reaches (to below 10⁻¹⁷: :func:`memory_blocks`) and the slow
processes are carried block by block from the first, so the values never depend on how the registers are read.
Memory is a few blocks whatever the duration.
"""

from __future__ import annotations

import functools
import math

import numpy as np

WHITE_BLOCK = 4096  # samples of white noise made at once
SLOW_STEP_S = 0.01  # the flicker's and the random walk's grid (s)
SLOW_BLOCK = 4096  # grid steps made at once (41 s)
CHUNK = 256  # samples of a sensor's whole noise made ahead at once (a drain then costs a slice)
SLOW_KEPT_BLOCKS = 4  # 2.7 min: a sample clock restarted within a chunk made ahead (65 s at 3.9 Hz) asks back less
BRIDGE_BLOCKS = 256  # a gap of more slow blocks than this (2.9 h) with no sample asked is bridged in one step
FLICKER_FLOOR_PER_B = 0.664  # IEEE Std 952: the Allan floor of bias instability B
FLICKER_TIMES_S = 10.0 ** np.arange(-1.0, 4.0 + 1e-9, 0.5)  # the bank's correlation times, two per decade
_FLAT_TAUS_S = np.logspace(math.log10(0.5), math.log10(2000.0), 200)  # where the bank's weights are fitted flat


def gauss_markov_avar(tau_s: np.ndarray, correlation_s: float) -> np.ndarray:
    """Allan variance of a first-order Gauss–Markov process of unit variance and correlation time T:
    (T/τ)² · (2τ/T − 3 + 4e^(−τ/T) − e^(−2τ/T)) (its autocorrelation e^(−|s|/T), averaged over τ)."""
    x = np.asarray(tau_s, float) / correlation_s
    return (2 * x - 3 + 4 * np.exp(-x) - np.exp(-2 * x)) / x**2


@functools.cache
def flicker_bank() -> tuple[np.ndarray, ...]:
    """Each process's variance per unit floor²: Σ_j w_j · gauss_markov_avar(τ, T_j) ≈ 1 over 0.5 s..2000 s."""
    nnls = _scipy_filters()[1]
    design = np.column_stack([gauss_markov_avar(_FLAT_TAUS_S, t) for t in FLICKER_TIMES_S])
    weights, _ = nnls(design, np.ones(len(_FLAT_TAUS_S)))
    return tuple(weights)


@functools.cache
def _scipy_filters():
    """(scipy.signal.lfilter, scipy.optimize.nnls), imported once, when an emulated IMU's noise is first set up
    (:class:`ImuNoise`), not when this module is: every bench command imports this module (the parts registry
    names the emulated twins, and the log's readers the parts), and scipy.signal's import alone is half a second
    of a command's start-up, which only an emulated run needs. An emulated IMU is built before its first
    transaction, so a served emulator pays the imports before it answers, not inside a transaction a link times."""
    from scipy.optimize import nnls
    from scipy.signal import lfilter

    return lfilter, nnls


def _lfilter(b, a, x, **options):
    return _scipy_filters()[0](b, a, x, **options)


def flicker_adev(tau_s: np.ndarray, floor: float) -> np.ndarray:
    """The bank's Allan deviation at ``tau_s`` for a floor ``floor`` (0.664·B)."""
    avar = sum(w * gauss_markov_avar(tau_s, t) for w, t in zip(flicker_bank(), FLICKER_TIMES_S, strict=True))
    return floor * np.sqrt(np.maximum(avar, 0.0))  # the formula loses its last digits far below the bank


def white_filter(density: float, rate_hz: float, bandwidth_hz: float) -> tuple[float, float]:
    """(a, gain) of the white noise's one-pole filter: y[n] = a·y[n−1] + gain·x[n], x standard normal."""
    a = (rate_hz - bandwidth_hz) / (rate_hz + bandwidth_hz) if bandwidth_hz < rate_hz else 0.0
    return a, (1.0 - a) * density * math.sqrt(rate_hz)


def noise_seed(rng: np.random.Generator) -> tuple[int, int]:
    """The seed of a chip's noise streams, drawn from the run's generator (so --seed makes them reproducible)."""
    return tuple(int(x) for x in rng.integers(0, 2**63, size=2))


def memory_blocks(a: float) -> int:
    """The blocks before a white block its filter runs over first: enough that a^(samples) < e^(−41) (< 10⁻¹⁷);
    one or two at 1 kHz and below, up to 8 at 8 kHz with a 5 Hz filter."""
    return max(1, math.ceil(41.0 / (-math.log(a) * WHITE_BLOCK)))


def _draws(entropy: tuple[int, ...], stream: int, block: int, shape: tuple[int, ...], kind: int = 0) -> np.ndarray:
    """Standard normal draws of one block, from a generator of its own (so any block can be made first); block −1
    is the one before the first (kind 0: the blocks; 1: a slow stream's start; 2: a bridge over a gap)."""
    return np.random.default_rng([*entropy, stream, kind, block + 1]).standard_normal(shape)


class WhiteNoise:
    """White noise of density N on three axes, as a function of the sample index (see the module's text)."""

    def __init__(self, entropy: tuple[int, ...], stream: int, density: float):
        self.entropy, self.stream, self.density = entropy, stream, density
        self._filtered: dict = {}  # (block, a, gain) -> (WHITE_BLOCK, 3), the newest two kept
        self._drawn: dict[int, np.ndarray] = {}  # block -> its standard normal draws, the newest _keep kept
        self._keep = 2

    def _draws(self, block: int) -> np.ndarray:
        """The block's draws; before block −1 (the noise's start) none."""
        if block < -1:
            return np.zeros((WHITE_BLOCK, 3))
        found = self._drawn.get(block)
        if found is None:
            found = self._drawn[block] = _draws(self.entropy, self.stream, block, (WHITE_BLOCK, 3))
            if len(self._drawn) > self._keep:
                del self._drawn[min(self._drawn)]
        return found

    def at(self, first: int, count: int, rate_hz: float, bandwidth_hz: float) -> np.ndarray:
        """(count, 3) noise of samples first..first+count−1 at this sample rate and filter bandwidth."""
        a, gain = white_filter(self.density, rate_hz, bandwidth_hz)
        stop = first + count
        b0, b1 = first // WHITE_BLOCK, (stop - 1) // WHITE_BLOCK
        if b0 == b1:
            start = first - b0 * WHITE_BLOCK
            return self._block(b0, a, gain)[start:start + count]
        blocks = np.vstack([self._block(b, a, gain) for b in range(b0, b1 + 1)])
        return blocks[first - b0 * WHITE_BLOCK:stop - b0 * WHITE_BLOCK]

    def _block(self, block: int, a: float, gain: float) -> np.ndarray:
        key = (block, a, gain)
        found = self._filtered.get(key)
        if found is None:
            if a == 0.0:
                found = gain * self._draws(block)
            else:
                before = memory_blocks(a)
                self._keep = max(self._keep, before + 1)
                x = np.vstack([self._draws(b) for b in range(block - before, block + 1)])
                found = _lfilter([gain], [1.0, -a], x, axis=0)[before * WHITE_BLOCK:]
            if len(self._filtered) >= 2:
                del self._filtered[next(iter(self._filtered))]
            self._filtered[key] = found
        return found


class SlowNoise:
    """The flicker floor (0.664·B) and the rate random walk (K) on three axes, as a function of time."""

    def __init__(self, entropy: tuple[int, ...], stream: int, bias_instability: float, rate_random_walk: float):
        self.entropy, self.stream = entropy, stream
        floor = FLICKER_FLOOR_PER_B * bias_instability
        self._sigma = floor * np.sqrt(np.array(flicker_bank()))  # each process's standard deviation
        self._phi = np.exp(-SLOW_STEP_S / FLICKER_TIMES_S)  # its step-to-step correlation
        self._walk_step = rate_random_walk * math.sqrt(SLOW_STEP_S)
        self._origin_s: float | None = None
        self._next_block = 0  # the next block to make
        self._state = self._sigma[None, :] * _draws(entropy, stream, 0, (3, len(self._sigma)), kind=1)  # stationary
        self._walk = np.zeros(3)
        self._blocks: dict[int, np.ndarray] = {}  # block -> (SLOW_BLOCK, 3) values, the newest few

    def at(self, times_s: np.ndarray) -> np.ndarray:
        """(n, 3) values at ``times_s`` (seconds, rising; the first call's first time is the grid's origin)."""
        if self._origin_s is None:
            self._origin_s = float(times_s[0])
        steps = np.floor((np.asarray(times_s) - self._origin_s) / SLOW_STEP_S + 1e-9).astype(np.int64)
        blocks = steps // SLOW_BLOCK
        first, last = int(blocks[0]), int(blocks[-1])
        while self._next_block <= last:
            self._make_block(first)
        if first == last:
            return self._blocks[first][steps - first * SLOW_BLOCK]
        table = np.vstack([self._blocks[b] for b in range(first, last + 1)])
        return table[steps - first * SLOW_BLOCK]

    def _make_block(self, wanted_first: int) -> None:
        block = self._next_block
        if wanted_first - block > BRIDGE_BLOCKS:
            self._bridge(wanted_first - 1 - block)
            block = self._next_block
        active = np.flatnonzero(self._sigma > 0)  # the bank's processes in use (a weight may be 0)
        w = _draws(self.entropy, self.stream, block, (SLOW_BLOCK, 3, len(active) + (self._walk_step > 0)))
        values = np.zeros((SLOW_BLOCK, 3))
        for column, j in enumerate(active):
            sigma, phi = self._sigma[j], self._phi[j]
            out = _lfilter([sigma * math.sqrt(1 - phi * phi)], [1.0, -phi], w[:, :, column], axis=0,
                           zi=(phi * self._state[:, j])[None, :])[0]
            values += out
            self._state[:, j] = out[-1]
        if self._walk_step > 0:
            walk = self._walk + np.cumsum(self._walk_step * w[:, :, -1], axis=0)
            values += walk
            self._walk = walk[-1]
        for old in [b for b in self._blocks if b < min(wanted_first, block - SLOW_KEPT_BLOCKS)]:
            del self._blocks[old]  # kept: the newest SLOW_KEPT_BLOCKS, and those the request asks for
        self._blocks[block] = values
        self._next_block = block + 1

    def _bridge(self, blocks: int) -> None:
        """Skip ``blocks`` whole blocks nobody asked for with the processes' exact transitions over the gap
        (the same statistics, not the numbers step-by-step generation would have made)."""
        steps = blocks * SLOW_BLOCK
        w = _draws(self.entropy, self.stream, self._next_block, (3, len(self._sigma) + 1), kind=2)
        decay = self._phi**steps
        self._state = decay * self._state + self._sigma * np.sqrt(1 - decay**2) * w[:, :-1]
        self._walk = self._walk + self._walk_step * math.sqrt(steps) * w[:, -1]
        self._next_block += blocks


class SensorNoise:
    """One sensor's noise on its three axes, in its own units (g, °/s): white + flicker + random walk."""

    def __init__(self, entropy: tuple[int, ...], stream: int, density: float, bias_instability: float = 0.0,
                 rate_random_walk: float = 0.0):
        self.white = WhiteNoise(entropy, 2 * stream, density) if density > 0 else None
        slow = bias_instability > 0 or rate_random_walk > 0
        self.slow = SlowNoise(entropy, 2 * stream + 1, bias_instability, rate_random_walk) if slow else None
        self._block: tuple | None = None  # (key, (CHUNK, 3) noise) of the newest chunk made by samples()

    def at(self, first: int, times_s: np.ndarray, rate_hz: float, bandwidth_hz: float) -> np.ndarray | None:
        """(n, 3) noise of the samples first.. at ``times_s``, None for a noiseless sensor."""
        noise = None
        if self.white is not None:
            noise = self.white.at(first, len(times_s), rate_hz, bandwidth_hz)
        if self.slow is not None:
            slow = self.slow.at(times_s)
            noise = slow if noise is None else noise + slow
        return noise

    def samples(self, first: int, count: int, clock: tuple[int, float, float], bandwidth_hz: float
                ) -> np.ndarray | None:
        """The same as :meth:`at` for samples on a sample clock ``clock`` = (index of its first sample, its time,
        its period): sample k at time t0 + (k − k0) · period. Made a chunk of CHUNK samples at a time and
        sliced, so a drain costs a slice; None for a noiseless sensor."""
        if self.white is None and self.slow is None:
            return None
        chunk = first // CHUNK
        if first + count > (chunk + 1) * CHUNK:  # across chunks (a long drain): worked out directly
            return self.at(first, self._times(first, count, clock), 1.0 / clock[2], bandwidth_hz)
        key = (chunk, clock, bandwidth_hz)
        if self._block is None or self._block[0] != key:
            start = max(chunk * CHUNK, clock[0])  # the clock's samples in this chunk
            noise = np.zeros((CHUNK, 3))
            noise[start - chunk * CHUNK:] = self.at(start, self._times(start, (chunk + 1) * CHUNK - start, clock),
                                                    1.0 / clock[2], bandwidth_hz)
            self._block = (key, noise)
        offset = first - chunk * CHUNK
        return self._block[1][offset:offset + count]

    @staticmethod
    def _times(first: int, count: int, clock: tuple[int, float, float]) -> np.ndarray:
        k0, t0, period = clock
        return t0 + np.arange(first - k0, first - k0 + count) * period


class ImuNoise:
    """An IMU's accelerometer and gyro noise streams (streams 0 and 1 of its seed), made again from the same seed
    when its error models are replaced."""

    def __init__(self, seed: tuple[int, ...]):
        self.seed = seed
        self._made: tuple | None = None  # ((accel, gyro models), (accel, gyro SensorNoise))
        _scipy_filters()  # the filters' imports now, with the emulated IMU, not at its first sample

    def streams(self, accel, gyro) -> tuple[SensorNoise, SensorNoise]:
        """For error models with noise_density, bias_instability and rate_random_walk (accel, gyro)."""
        made = self._made
        if made is None or made[0][0] is not accel or made[0][1] is not gyro:
            made = self._made = ((accel, gyro), tuple(
                SensorNoise(self.seed, stream, m.noise_density, m.bias_instability, m.rate_random_walk)
                for stream, m in enumerate((accel, gyro))))
        return made[1]
