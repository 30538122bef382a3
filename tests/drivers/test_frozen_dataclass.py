"""drivers.readings.frozen_dataclass: a frozen dataclass like dataclass(frozen=True) in everything but the speed
of its __init__, for the readings a recording makes at the samples' rate."""

import dataclasses
import inspect

import numpy as np
import pytest

from drivers.ak8963 import MagReading
from drivers.mpu9250 import FifoRead, ImuCounts
from drivers.readings import frozen_dataclass
from drivers.tcs34725 import LuxCct, RgbcReading
from procedures.imu_stream import ImuBatch


@frozen_dataclass
class Quick:
    a: int
    b: str = "b"
    c: tuple = ()


@dataclasses.dataclass(frozen=True)
class Plain:
    a: int
    b: str = "b"
    c: tuple = ()


def test_it_takes_the_arguments_a_frozen_dataclass_takes_and_holds_the_same_fields():
    assert str(inspect.signature(Quick)) == str(inspect.signature(Plain))
    for args, kwargs in (((1,), {}), ((1, "x"), {}), ((), {"a": 2, "c": (3,)}), ((4,), {"b": "y", "c": ()})):
        quick, plain = Quick(*args, **kwargs), Plain(*args, **kwargs)
        assert dataclasses.astuple(quick) == dataclasses.astuple(plain)
        assert repr(quick).replace("Quick", "Plain") == repr(plain)
    with pytest.raises(TypeError):
        Quick()  # a field without a default is required, as ever
    with pytest.raises(TypeError):
        Quick(1, "x", (), 4)


def test_it_stays_frozen_equal_hashable_and_replaceable():
    quick = Quick(1, "x")
    with pytest.raises(dataclasses.FrozenInstanceError):
        quick.a = 2
    with pytest.raises(dataclasses.FrozenInstanceError):
        del quick.b
    assert quick == Quick(1, "x") and quick != Quick(2, "x") and hash(quick) == hash(Quick(1, "x"))
    changed = dataclasses.replace(quick, a=5)
    assert changed == Quick(5, "x") and quick.a == 1


def test_fields_it_cannot_make_as_the_decorator_would_are_refused():
    with pytest.raises(TypeError, match="plain fields only"):
        @frozen_dataclass
        class WithFactory:
            a: list = dataclasses.field(default_factory=list)
    with pytest.raises(TypeError, match="plain fields only"):
        @frozen_dataclass
        class WithPostInit:
            a: int

            def __post_init__(self):
                pass


@pytest.mark.parametrize("made", [
    lambda: ImuCounts(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1)),
    lambda: FifoRead(ImuCounts(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1)), False),
    lambda: MagReading(np.zeros(3), (0, 0, 0), False, False),
    lambda: RgbcReading(1, 2, 3, 4, 0xFF, 1),
    lambda: LuxCct(0.0, 1.0, None),
    lambda: ImuBatch(*(np.zeros(1),) * 7, overflowed=False),
], ids=["ImuCounts", "FifoRead", "MagReading", "RgbcReading", "LuxCct", "ImuBatch"])
def test_the_readings_of_the_sample_rate_are_frozen_dataclasses_still(made):
    value = made()
    assert dataclasses.is_dataclass(value)
    field = dataclasses.fields(value)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(value, field, None)
