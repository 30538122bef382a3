"""A link fault ends a step as an ERROR whose sentence is the fault's own (it names the link).

Drivers raise :class:`~drivers.i2c.LinkFaultError` (an I2C error) when the link
between host and bus lost or corrupted bytes. The runner words a plain I2C error
as trouble with the unit's power and wiring; for a link fault that advice would
be wrong, so each procedure's steps pass the error on as a
:class:`LinkFaultHardwareError`, whose message the runner shows as it is.
"""

from __future__ import annotations

from dataclasses import replace

from bench.errors import HardwareError
from bench.procedure import Step
from drivers.i2c import LinkFaultError


class LinkFaultHardwareError(HardwareError):
    """A link fault, as the error that ends a run: ERROR, exit 3, the sentence naming the link."""


def _named(run):
    def step(ctx) -> None:
        try:
            run(ctx)
        except LinkFaultError as exc:
            raise LinkFaultHardwareError(str(exc)) from exc

    return step


def naming_link_faults(steps: list[Step]) -> list[Step]:
    """The same steps, each ending in a :class:`LinkFaultHardwareError` on a link fault."""
    return [replace(step, run=_named(step.run)) for step in steps]
