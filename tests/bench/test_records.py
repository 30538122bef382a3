"""The run's outcome is decided from its record alone."""

import math

from bench.run.records import MeasurementSpec, Outcome, RunRecord, StepRecord, decide_outcome


def record(*values_and_limits, error=None, aborted=None):
    r = RunRecord("p", "SN", "st", "0", 0.0)
    r.steps = [StepRecord("s", "S", Outcome.PASS)]
    for value, low, high in values_and_limits:
        r.measurements.append(MeasurementSpec("m", "u", "", low, high).judge(value, "s"))
    r.error, r.aborted = error, aborted
    return r


def test_values_inside_limits_pass_inclusively():
    assert decide_outcome(record((1.0, 0.0, 1.0), (-5.0, -5.0, None))) is Outcome.PASS


def test_one_value_outside_fails():
    assert decide_outcome(record((1.0, 0.0, 2.0), (2.5, 0.0, 2.0))) is Outcome.FAIL


def test_a_nan_is_never_inside_its_limits():
    assert MeasurementSpec("m", "u", "").judge(math.nan, "s").outcome is Outcome.FAIL


def test_error_beats_fail_and_abort_beats_error():
    assert decide_outcome(record((9.0, 0.0, 1.0), error="bus gone")) is Outcome.ERROR
    assert decide_outcome(record((9.0, 0.0, 1.0), error="bus gone", aborted="operator")) is Outcome.ABORTED


def test_a_run_without_measurements_cannot_pass():
    assert decide_outcome(record()) is Outcome.ERROR
