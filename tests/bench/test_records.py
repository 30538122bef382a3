"""The run's outcome is decided from its record alone."""

import math

from bench.run.records import MeasurementSpec, Outcome, RunRecord, StepRecord, decide_outcome, rejudge, same_value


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


def _logged(value, low, high, outcome):
    return {"name": "m", "unit": "mg", "value": value, "low": low, "high": high, "outcome": outcome, "step": "s"}


def test_rejudge_decides_a_logged_run_by_the_live_rule():
    result = {"procedure": "p", "steps": [{"name": "s", "title": "S", "outcome": "PASS"}], "error": None,
              "aborted": None}
    judged, outcome = rejudge(result, [_logged(5.0, 0.0, 10.0, "PASS")])
    assert outcome is Outcome.PASS and judged[0].outcome is Outcome.PASS
    judged, outcome = rejudge(result, [_logged(11.0, 0.0, 10.0, "PASS")])  # the log's own verdict is not trusted
    assert outcome is Outcome.FAIL and judged[0].outcome is Outcome.FAIL
    _, outcome = rejudge(result, [_logged(None, 0.0, 10.0, "FAIL")])  # a value that was not finite
    assert outcome is Outcome.FAIL
    _, outcome = rejudge({**result, "error": "the unit stopped answering"}, [_logged(5.0, 0.0, 10.0, "PASS")])
    assert outcome is Outcome.ERROR
    _, outcome = rejudge({**result, "aborted": "Ctrl-C"}, [])
    assert outcome is Outcome.ABORTED
    _, outcome = rejudge(result, [])
    assert outcome is Outcome.ERROR


def test_same_value_is_one_relative_tolerance_and_absent_matches_absent():
    assert same_value(1000.0, 1000.0 * (1 + 5e-10)) and not same_value(1000.0, 1000.0 * (1 + 5e-9))
    assert same_value(0.0, 5e-10) and not same_value(0.0, 5e-9)  # absolute below 1
    assert same_value(None, None) and same_value(None, float("nan")) and not same_value(None, 0.0)
