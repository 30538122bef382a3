"""The emulator's clock moves only by what is slept or spent on a wire, never backwards."""

from bench.run.clock import VirtualClock


def test_time_spent_on_a_wire_moves_the_clock_as_a_sleep_does():
    slept, spent = VirtualClock(start=1000.0), VirtualClock(start=1000.0)
    for seconds in (0.001, 2.5e-5, 0.0, -0.5, 3.0):
        slept.sleep(seconds)
        spent.advance(seconds)
        assert spent.now() == slept.now()
    assert spent.now() == 1000.0 + 0.001 + 2.5e-5 + 3.0  # the zero and the negative moved nothing


def test_a_virtual_clock_starts_where_it_is_told():
    assert VirtualClock(start=12.5).now() == 12.5 and VirtualClock(start=12.5).is_virtual
