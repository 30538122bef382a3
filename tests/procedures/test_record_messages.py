"""The recording's hand-encoded /mag/sample and /light/reading messages are the bytes json.dumps makes.

The run log writes ``json.dumps(message, separators=(",", ":"))`` of every message it is given as a dict;
the recording encodes its magnetometer samples and face readings by hand for speed, and a log must not be able
to tell (readers, ``bench log verify``, replays and re-analysis see the same bytes). Anything the hand encoding
is not for (a float JSON has no number for, a name JSON would escape, a field of another type) falls back to
json.dumps, never to other bytes.
"""

import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.ak8963 import MagReading
from drivers.tcs34725 import RANGE_LADDER, RgbcReading, dn40
from procedures.record import messages


def dumped(message: dict) -> bytes:
    return json.dumps(message, separators=(",", ":")).encode()


floats = st.floats(allow_nan=False, allow_infinity=False)
counts = st.integers(-32768, 32767)


@settings(max_examples=300, deadline=None)
@given(st.tuples(floats, floats, floats), st.tuples(counts, counts, counts), st.booleans(), st.booleans(),
       st.floats(0, 4e9), st.sampled_from(["poll", "fifo"]))
def test_a_magnetometer_sample_is_what_json_dumps_makes(field, raw, overflow, overrun, sample_time, source):
    reading = MagReading(np.array(field), raw, overflow, overrun)
    message = messages.mag_sample(sample_time, source, reading)
    assert messages.encoded(message) == dumped(message)


def test_magnetometer_extremes_and_signed_zeros_are_what_json_dumps_makes():
    for field in ([0.0, -0.0, 4912.0], [-4912.0, 1e-300, -5e-324], [1.7976931348623157e308, 0.1, -0.30000000000000004]):
        reading = MagReading(np.array(field), (-32768, 0, 32767), True, False)
        message = messages.mag_sample(1.8e9 + 0.123456789, "poll", reading)
        assert messages.encoded(message) == dumped(message) != b""


@settings(max_examples=300, deadline=None)
@given(st.tuples(*[st.integers(0, 65535)] * 4), st.sampled_from(RANGE_LADDER), st.floats(0, 4e9),
       st.text(min_size=1, max_size=8), st.integers(0, 7))
def test_a_light_reading_is_what_json_dumps_makes(rgbc, setting, time_s, face, channel):
    atime, gain = setting
    reading = RgbcReading(*rgbc, atime, gain)
    light = dn40(*rgbc, atime, gain)
    message = messages.light_reading(time_s, face, channel, reading, light.lux, light.cct_k)
    encoded = messages.encoded(message)
    assert encoded is None or encoded == dumped(message)
    if face.isascii() and face.isprintable() and not set(face) & set('"\\'):
        assert encoded == dumped(message)  # a plain face name is encoded by hand, not left to json.dumps


def test_what_the_hand_encoding_is_not_for_is_left_to_json_dumps():
    reading = MagReading(np.array([float("nan"), 0.0, 1.0]), (0, 0, 0), False, False)
    assert messages.encoded(messages.mag_sample(1.0, "poll", reading)) is None  # json writes NaN, not a number
    rgbc = RgbcReading(1, 2, 3, 4, *RANGE_LADDER[1])
    assert messages.encoded(messages.light_reading(1.0, '+X "sun"', 0, rgbc, 1.0, None)) is None  # escaped
    assert messages.encoded(messages.light_reading(1.0, "+X", 0, rgbc, np.float64(1.0), None)) is None  # not float
    assert messages.encoded({"time": 1.0}) is None  # a message of another shape
    plain = messages.light_reading(1.0, "+X", 0, rgbc, 2.5, None)
    assert messages.encoded(plain) == dumped(plain) and b'"cct_k":null' in dumped(plain)


# -- the messages made straight from the readings (no dict) are the plain path's bytes ---------------------------
any_floats = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([1e308, -1e308, -0.0, 5e-324])


@settings(max_examples=300, deadline=None)
@given(st.tuples(any_floats, any_floats, any_floats), st.tuples(counts, counts, counts) | st.just((True, 0, 1)),
       st.booleans(), st.booleans(), any_floats, st.sampled_from(["poll", "fifo", 'po"ll']))
def test_a_magnetometer_sample_made_from_the_reading_is_the_plain_path_s(field, raw, overflow, overrun, sample_time,
                                                                           source):
    reading = MagReading(np.array(field), raw, overflow, overrun)
    plain = messages.encoded(messages.mag_sample(sample_time, source, reading))
    assert messages.mag_sample_encoded(sample_time, source, reading) == plain
    if plain is not None:
        assert plain == dumped(messages.mag_sample(sample_time, source, reading))


def test_a_magnetometer_sample_the_hand_encoding_is_not_for_is_left_to_json_dumps():
    for reading, sample_time in ((MagReading(np.array([1e308, 1e308, 0.0]), (0, 0, 0), False, False), 1.0),  # sum inf
                                 (MagReading(np.array([1.0, 2.0]), (0, 0, 0), False, False), 1.0),  # two axes
                                 (MagReading(np.array([1.0, 2.0, 3.0]), (0, 0, 0), np.bool_(True), False), 1.0),
                                 (MagReading(np.array([1.0, 2.0, 3.0], np.float32), (0, 0, 0), False, False), 1.0),
                                 (MagReading(np.array([1.0, 2.0, 3.0]), (0, 0, 0), False, False), np.float64(1.0))):
        message = messages.mag_sample(sample_time, "poll", reading)
        assert messages.mag_sample_encoded(sample_time, "poll", reading) == messages.encoded(message)
    big = MagReading(np.array([1e308, 1e308, 0.0]), (0, 0, 0), False, False)  # finite, though their sum is not
    assert messages.mag_sample_encoded(1.0, "poll", big) == dumped(messages.mag_sample(1.0, "poll", big))


@settings(max_examples=300, deadline=None)
@given(st.tuples(*[st.integers(0, 65535)] * 4), st.sampled_from(RANGE_LADDER), any_floats,
       st.text(min_size=1, max_size=8), st.integers(0, 7), any_floats, st.none() | any_floats)
def test_a_light_reading_made_from_the_reading_is_the_plain_path_s(rgbc, setting, time_s, face, channel, lux, cct_k):
    reading = RgbcReading(*rgbc, *setting)
    plain = messages.encoded(messages.light_reading(time_s, face, channel, reading, lux, cct_k))
    assert messages.light_reading_encoded(time_s, face, channel, reading, lux, cct_k) == plain
    light = dn40(*rgbc, *setting)  # as the recording computes them
    made = messages.light_reading_encoded(time_s, "+X", channel, reading, light.lux, light.cct_k)
    assert made == messages.encoded(messages.light_reading(time_s, "+X", channel, reading, light.lux, light.cct_k))


def test_a_light_reading_of_numpy_numbers_is_left_to_json_dumps():
    reading = RgbcReading(np.int64(1), 2, 3, 4, *RANGE_LADDER[1])
    assert messages.light_reading_encoded(1.0, "+X", 0, reading, 1.0, None) is None
    assert messages.light_reading_encoded(1.0, "+X", np.int64(0), RgbcReading(1, 2, 3, 4, *RANGE_LADDER[1]), 1.0,
                                          2000.0) is None
    assert messages.light_reading_encoded(1.0, "+X", 0, RgbcReading(1, 2, 3, 4, *RANGE_LADDER[1]), 1.0,
                                          np.float64(2000.0)) is None


# -- the messages as the log's writer process makes them, from the readings' fields -------------------------------
@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.tuples(any_floats, any_floats, any_floats), st.tuples(counts, counts, counts),
                          st.booleans(), st.booleans(), any_floats), min_size=1, max_size=6),
       st.sampled_from(["poll", "fifo"]))
def test_a_magnetometer_sample_from_its_fields_is_the_reading_s_message(samples, source):
    # one encoder for all, as in a recording: what its cache of the field's reprs gives must be each value's own
    encoder = messages.MagSamples()
    for field, raw, overflow, overrun, sample_time in samples + samples:
        reading = MagReading(np.array(field), raw, overflow, overrun)
        expected = messages.mag_sample_encoded(sample_time, source, reading) or dumped(
            messages.mag_sample(sample_time, source, reading))
        assert encoder.encode(*messages.mag_fields(sample_time, source, reading)) == expected


def test_the_field_s_signed_zeros_are_not_mixed_up_by_the_cache():
    encoder = messages.MagSamples()
    for field in ([0.0, -0.0, 1.5], [-0.0, 0.0, 1.5], [0.0, -0.0, 1.5]):
        reading = MagReading(np.array(field), (0, 0, 1), False, False)
        assert encoder.encode(*messages.mag_fields(2e9, "poll", reading)) == dumped(
            messages.mag_sample(2e9, "poll", reading))
