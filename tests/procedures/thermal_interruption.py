"""A thermal run broken by the chamber's sensor at its fourth set point: what the resume tests start from."""

from bench.run.records import Outcome
from bench.run.runner import execute


def run_broken_at_the_fourth_set_point(setup, bench):
    """Execute ``setup`` with the emulated chamber's sensor breaking as the fourth set point is taken; the run ends
    ERROR with the first three set points done (its log is what ``--resume`` continues)."""
    take = setup.procedure.take

    def break_at_the_fourth(ctx, index):
        if index == 3:
            bench.chamber_twin.inject("sensor-break")
        take(ctx, index)

    setup.procedure.take = break_at_the_fourth
    first = execute(setup)
    assert first.outcome is Outcome.ERROR and len(first.result["data"]["setpoints"]) == 3
    return first
