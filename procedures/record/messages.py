"""The recording's /mag/sample and /light/reading messages, and their JSON encoded by hand.

A 1 kHz recording logs a magnetometer sample every 10 ms and a face's reading every few ms, and
``json.dumps`` of the message's dict is most of what each costs. :func:`encoded` makes the bytes
``json.dumps(message, separators=(",", ":"))`` makes of the same dict (the tests hold it to that for many
values), when every field is of the plain type the schema (bench.log.schema) gives it and every float is
finite; otherwise it returns None and the message goes through ``json.dumps`` as it always did.
:func:`mag_sample_encoded` and :func:`light_reading_encoded` make the same bytes straight from the reading,
without the dict, for the 100 samples and ~40 readings of each second of a recording.
"""

from __future__ import annotations

import math

import numpy as np

from bench.log.json_bytes import json_bytes
from drivers.ak8963 import MagReading
from drivers.tcs34725 import RgbcReading

_BOOL = {True: "true", False: "false"}
_SOURCES = ("poll", "fifo")  # a magnetometer sample's sources (plain names: written as they are)


def mag_sample(sample_time: float, source: str, reading) -> dict:
    """The /mag/sample message of one drivers.ak8963.MagReading (field in µT, accelerometer frame)."""
    return {"sample_time": sample_time, "source": source, "field_uT": reading.field_uT.tolist(),
            "raw_counts": list(reading.raw_counts), "overflow": reading.overflow, "data_overrun": reading.data_overrun}


def light_reading(time_s: float, face: str, mux_channel: int, reading, lux: float, cct_k: float | None) -> dict:
    """The /light/reading message of one drivers.tcs34725.RgbcReading of a face during the recording."""
    return {"time": time_s, "face": face, "mux_channel": mux_channel, "phase": "record", "lamp": None,
            **reading.as_dict(), "lux": lux, "cct_k": cct_k}


def mag_sample_encoded(sample_time: float, source: str, reading) -> bytes | None:
    """``encoded(mag_sample(sample_time, source, reading))``, made without the dict: the checks :func:`encoded`
    makes field by field are made at once (every float finite: their sum is, unless it overflows, and then
    the plain path is taken), and anything else takes the plain path too."""
    try:
        field = reading.field_uT.tolist()
    except AttributeError:  # not an array: encoded() says
        field = None
    data = _mag_fields_encoded(sample_time, source, field, getattr(reading, "raw_counts", None),
                               getattr(reading, "overflow", None), getattr(reading, "data_overrun", None), repr)
    return encoded(mag_sample(sample_time, source, reading)) if data is None else data


def _mag_fields_encoded(sample_time, source, field, raw, overflow, overrun, text) -> bytes | None:
    """:func:`mag_sample_encoded`'s bytes from the reading's fields (``field`` a list), each field float's text
    ``text(x)`` (its repr); None when a field is not plain (three floats, three ints, two bools, a known source,
    every float finite)."""
    try:
        x, y, z = field
        hx, hy, hz = raw
    except (ValueError, TypeError):  # not three of each
        return None
    if (type(sample_time) is not float or type(x) is not float or type(y) is not float or type(z) is not float
            or type(hx) is not int or type(hy) is not int or type(hz) is not int or type(overflow) is not bool
            or type(overrun) is not bool or type(source) is not str or source not in _SOURCES
            or not math.isfinite(sample_time + x + y + z)):
        return None
    return (f'{{"sample_time":{sample_time!r},"source":"{source}","field_uT":[{text(x)},{text(y)},{text(z)}],'
            f'"raw_counts":[{hx},{hy},{hz}],"overflow":{_BOOL[overflow]},"data_overrun":{_BOOL[overrun]}}}'
            ).encode()


def light_reading_encoded(time_s: float, face: str, mux_channel: int, reading, lux: float,
                          cct_k: float | None) -> bytes | None:
    """``encoded(light_reading(...))`` of the same arguments, made without the dict (as :func:`mag_sample_encoded`:
    the floats' finiteness checked at once, anything not plain left to the plain path)."""
    counts = (reading.clear, reading.red, reading.green, reading.blue, reading.atime, reading.gain, mux_channel)
    integration_ms, saturated = reading.integration_ms, reading.saturated
    cct = 0.0 if cct_k is None else cct_k
    if (list(map(type, counts)) != _SEVEN_INTS or type(time_s) is not float or type(integration_ms) is not float
            or type(lux) is not float or type(cct) is not float or type(saturated) is not bool
            or not math.isfinite(time_s + integration_ms + lux + cct) or not _plain_name(face)):
        return encoded(light_reading(time_s, face, mux_channel, reading, lux, cct_k))
    c, r, g, b, atime, gain, channel = counts
    return (f'{{"time":{time_s!r},"face":"{face}","mux_channel":{channel},"phase":"record","lamp":null,'
            f'"clear":{c},"red":{r},"green":{g},"blue":{b},"atime":{atime},"gain":{gain},'
            f'"integration_ms":{integration_ms!r},"saturated":{_BOOL[saturated]},"lux":{lux!r},'
            f'"cct_k":{"null" if cct_k is None else repr(cct_k)}}}').encode()


class _Reprs(dict):
    """``reprs[x]`` is ``repr(x)``, made once per value: a field component is its count times a fixed factor, and
    at rest a few hundred counts recur (keys compare as floats do: 0.0 and -0.0 would share an entry, so a
    zero is never looked up here). Cleared when it holds ``MOST``."""

    MOST = 1 << 12

    def __missing__(self, x: float) -> str:
        if len(self) >= self.MOST:
            self.clear()
        text = self[x] = repr(x)
        return text


class MagSamples:
    """/mag/sample messages from :func:`mag_fields` (plain values, which a separate log writer process takes at
    a microsecond's pickling): the bytes :func:`mag_sample_encoded` makes, else json.dumps of the dict. The
    fields as :func:`mag_fields` gives them are encoded as they are, without a MagReading made of them."""

    def __init__(self) -> None:
        self._reprs = _Reprs()

    def __getstate__(self) -> dict:  # its cache stays behind (a separate writer process makes its own)
        return {}

    def __setstate__(self, state: dict) -> None:
        self.__init__()

    def _text(self, x: float) -> str:
        return self._reprs[x] if x else repr(x)  # (0.0 and -0.0: see _Reprs)

    def encode(self, sample_time: float, source: str, reading) -> bytes:
        if type(reading) is tuple:
            data = _mag_fields_encoded(sample_time, source, *reading, self._text)
            if data is not None:
                return data
            field, raw, overflow, overrun = reading
            reading = MagReading(np.array(field), raw, overflow, overrun)
        data = mag_sample_encoded(sample_time, source, reading)
        return json_bytes(mag_sample(sample_time, source, reading)) if data is None else data


def mag_fields(sample_time: float, source: str, reading) -> tuple:
    """:class:`MagSamples`'s arguments: a drivers.ak8963.MagReading as its fields (another kind of reading as it is)."""
    if type(reading) is MagReading and type(reading.field_uT) is np.ndarray and reading.field_uT.dtype == float:
        reading = (reading.field_uT.tolist(), reading.raw_counts, reading.overflow, reading.data_overrun)
    return sample_time, source, reading


class LightReadings:
    """/light/reading messages from :func:`light_fields` (as :class:`MagSamples`)."""

    def encode(self, time_s: float, face: str, mux_channel: int, reading, lux: float, cct_k: float | None) -> bytes:
        if type(reading) is tuple:
            reading = RgbcReading(*reading)
        data = light_reading_encoded(time_s, face, mux_channel, reading, lux, cct_k)
        return json_bytes(light_reading(time_s, face, mux_channel, reading, lux, cct_k)) if data is None else data


def light_fields(time_s: float, face: str, mux_channel: int, reading, lux: float, cct_k: float | None) -> tuple:
    """:class:`LightReadings`'s arguments: a drivers.tcs34725.RgbcReading as its six counts (another kind as it is)."""
    if type(reading) is RgbcReading:
        reading = (reading.clear, reading.red, reading.green, reading.blue, reading.atime, reading.gain)
    return time_s, face, mux_channel, reading, lux, cct_k


def _plain_name(x) -> bool:
    """A str that JSON writes as it is, between quotes (nothing it would escape)."""
    return type(x) is str and x.isascii() and x.isprintable() and '"' not in x and "\\" not in x


def _float(x) -> str:
    if type(x) is not float or not math.isfinite(x):
        raise _NotPlain
    return repr(x)


def _int(x) -> str:
    if type(x) is not int:
        raise _NotPlain
    return str(x)


def _bool(x) -> str:
    if type(x) is not bool:
        raise _NotPlain
    return _BOOL[x]


def _name(x) -> str:
    if not _plain_name(x):
        raise _NotPlain  # anything JSON would escape
    return x


class _NotPlain(Exception):
    """A field is not of the plain type (or value) the hand-made encoding is for."""


def _mag(m: dict) -> str:
    x, y, z = m["field_uT"]
    hx, hy, hz = m["raw_counts"]
    return (f'{{"sample_time":{_float(m["sample_time"])},"source":"{_name(m["source"])}",'
            f'"field_uT":[{_float(x)},{_float(y)},{_float(z)}],"raw_counts":[{_int(hx)},{_int(hy)},{_int(hz)}],'
            f'"overflow":{_bool(m["overflow"])},"data_overrun":{_bool(m["data_overrun"])}}}')


def _light(m: dict) -> str:
    cct = "null" if m["cct_k"] is None else _float(m["cct_k"])
    lamp = "null" if m["lamp"] is None else _int(m["lamp"])
    return (f'{{"time":{_float(m["time"])},"face":"{_name(m["face"])}","mux_channel":{_int(m["mux_channel"])},'
            f'"phase":"{_name(m["phase"])}","lamp":{lamp},"clear":{_int(m["clear"])},"red":{_int(m["red"])},'
            f'"green":{_int(m["green"])},"blue":{_int(m["blue"])},"atime":{_int(m["atime"])},'
            f'"gain":{_int(m["gain"])},"integration_ms":{_float(m["integration_ms"])},'
            f'"saturated":{_bool(m["saturated"])},"lux":{_float(m["lux"])},"cct_k":{cct}}}')


_SEVEN_INTS = [int] * 7

_KEYS = {("sample_time", "source", "field_uT", "raw_counts", "overflow", "data_overrun"): _mag,
         ("time", "face", "mux_channel", "phase", "lamp", "clear", "red", "green", "blue", "atime", "gain",
          "integration_ms", "saturated", "lux", "cct_k"): _light}


def encoded(message: dict) -> bytes | None:
    """``json.dumps(message, separators=(",", ":")).encode()`` for a message made by :func:`mag_sample` or
    :func:`light_reading` with plain fields; None for any other message (its keys in another order, a field
    of another type, a float JSON has no number for)."""
    encode = _KEYS.get(tuple(message))
    if encode is None:
        return None
    try:
        return encode(message).encode()
    except (_NotPlain, ValueError, TypeError):  # ValueError, TypeError: a list of another length or kind
        return None

