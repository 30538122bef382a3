"""The emulated AK8963 works out a block of measurements' counts at once while the field stays the same: every
measurement must be the one the one-by-one path makes (the same noise draw, the same rounding and clipping, the
same HOFL), through changes of the field (a move, a field past the range), of the output width and of the ASA,
and with self-test measurements drawing from the same generator in between."""

import numpy as np
import pytest

from drivers.emulated import ak8963 as twin
from fixtures.profile import parse_profile
from fixtures.world import EmulatedWorld

ST1, CNTL1, ASTC = 0x02, 0x0A, 0x0C
CONTINUOUS_16BIT, CONTINUOUS_14BIT, SELF_TEST_16BIT, POWER_DOWN = 0x16, 0x06, 0x18, 0x00
PROFILE = {"ak8963": {"noise_uT": 0.4, "hard_iron_uT": [12.0, -8.0, 5.0], "asa": [176, 128, 64]}}


def chip() -> twin.EmulatedAK8963:
    profile = parse_profile(PROFILE, "test")
    world = EmulatedWorld(None, lab_field_uT=profile.magnetometer.lab_field_uT)
    return twin.EmulatedAK8963(world, profile.magnetometer, np.random.default_rng(11))


class OneByOne(twin.EmulatedAK8963):
    """The same chip with no block ever worked out: every measurement one by one."""

    def _measured(self, t, constants):
        self._steady = None  # never the same field twice in a row
        return super()._measured(t, constants)


def one_by_one() -> OneByOne:
    reference = chip()
    reference.__class__ = OneByOne
    return reference


def script(ak, t0: float, step: int) -> None:
    """What changes at poll ``step``: the field, the output width, the ASA, a self-test in between."""
    if step == 150:
        ak.world.lab_field_uT = np.array([25.0, -40.0, 12.0])  # a new field (a move)
    elif step == 300:
        ak.world.lab_field_uT = np.array([6000.0, 200.0, -7000.0])  # past the range: HOFL, clipped counts
    elif step == 420:
        ak.transaction(bytes([CNTL1, CONTINUOUS_14BIT]), 0, t0)
    elif step == 520:
        ak.model = type(ak.model)(**{**vars(ak.model), "asa": (100, 200, 128)})  # a model replaced
    elif step == 640:  # a self-test measurement (its own draws from the generator), then continuous again
        ak.transaction(bytes([CNTL1, POWER_DOWN]), 0, t0)
        ak.transaction(bytes([ASTC, 0x40]), 0, t0)
        ak.transaction(bytes([CNTL1, SELF_TEST_16BIT]), 0, t0)
        ak.transaction(bytes([ST1]), 8, t0 + 0.008)
        ak.transaction(bytes([ASTC, 0x00]), 0, t0 + 0.008)
        ak.transaction(bytes([CNTL1, CONTINUOUS_16BIT]), 0, t0 + 0.008)
    elif step == 700:
        ak.world.lab_field_uT = np.array([20.0, 5.0, -45.0])


@pytest.mark.parametrize("poll_s", [0.01, 0.0037, 0.023])  # every measurement read once; several per poll; overruns
def test_block_counts_are_the_one_by_one_counts(poll_s):
    fast, slow = chip(), one_by_one()
    for ak in (fast, slow):
        ak.transaction(bytes([CNTL1, CONTINUOUS_16BIT]), 0, 0.0)
    t = 0.0
    for step in range(900):  # past three blocks of noise draws
        t += poll_s
        for ak in (fast, slow):
            script(ak, t, step)
        got, expected = fast.transaction(bytes([ST1]), 8, t), slow.transaction(bytes([ST1]), 8, t)
        assert got == expected, step
        t += 0.01 if step == 640 else 0.0
    assert fast._normals_at == slow._normals_at and fast.rng.bit_generator.state == slow.rng.bit_generator.state
    assert fast._counts_block is not None  # the blocks were used, not only the one-by-one path


def test_a_field_that_is_not_finite_is_refused_as_one_by_one_refuses_it():
    fast = chip()
    fast.transaction(bytes([CNTL1, CONTINUOUS_16BIT]), 0, 0.0)
    fast.transaction(bytes([ST1]), 8, 0.015)
    fast.transaction(bytes([ST1]), 8, 0.025)  # the same field twice: a block from here
    fast.world.lab_field_uT = np.array([np.nan, 0.0, 1.0])
    with pytest.raises(ValueError):  # round() of NaN, as the one-by-one path always raised
        for k in range(3, 6):
            fast.transaction(bytes([ST1]), 8, k * 0.01 + 0.005)


def test_a_drifting_offset_is_measured_one_by_one_with_one_noise_draw_each_in_order():
    # the hard iron's drift needs the die temperature at each measurement: m = soft_iron · B_body + hard_iron +
    # tempco · (T − 25 °C) + noise, each measurement's noise the generator's next normal(0, noise_uT, 3)
    ak = chip()
    ak.model = type(ak.model)(**{**vars(ak.model), "offset_tempco_uT_per_c": np.array([0.1, -0.2, 0.05])})
    ak.world.die_temperature_c = lambda t: 25.0 + 300.0 * t  # warming up
    ak.transaction(bytes([CNTL1, CONTINUOUS_16BIT]), 0, 0.0)
    reference = np.random.default_rng(11)
    model = ak.model
    base = model.soft_iron @ ak.world.field_body_uT(0.0) + model.hard_iron_uT
    adjustment = (np.asarray(model.asa) - 128) / 256 + 1
    for k in range(1, 600):  # past two blocks of noise draws
        got = ak.transaction(bytes([ST1]), 8, k * 0.01 + 0.0005)
        m = base + model.offset_tempco_uT_per_c * (300.0 * k * 0.01) + reference.normal(0.0, model.noise_uT, 3)
        expected = np.clip(np.round(np.array([m[1], m[0], -m[2]]) / 0.15 / adjustment), -32760, 32760)
        assert np.frombuffer(got[1:7], "<i2").tolist() == expected.tolist(), k
