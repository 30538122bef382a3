"""Light readings that must repeat: a reading that disagrees with its own repeats is replaced by a new one.

The procedures take several readings of every face at each setting anyway
(:mod:`bench.analysis.light_plausibility` says when they disagree). A reading
the sensor cannot have produced is not used: it goes into the log as a
``link_fault`` event with the readings as evidence, and is replaced by a fresh
reading of that face (only then does the run cost extra bus traffic; the faces
integrate together, so every face is read again and the others' new readings
are left unused). Readings that keep disagreeing end the run as an ERROR naming
the link, never as a wrong sun vector that would FAIL a good unit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from bench.analysis.light_plausibility import describe, disagreeing
from drivers.i2c import link_fault, link_name

MAX_RETAKES = 3


def repeatable(ctx, names: Sequence[str], readings: list[list], more: Callable[[int], list[list]],
               noise: Sequence[float | None], what: str) -> list[list]:
    """``readings`` (per face, its repeats), each disagreeing one replaced until every face's agree.

    ``more(k)`` takes k further readings of every face (per face, a list); ``names`` are the faces,
    ``noise`` one reading's noise per face (None: estimate it from the repeats), ``what`` says which
    readings these are, for the sentences ("in the dark frame at 154 ms ×1").
    """
    sets = [list(r) for r in readings]
    for attempt in range(MAX_RETAKES + 1):
        bad = {i: idx for i, (readings_i, n) in enumerate(zip(sets, noise, strict=True))
               if (idx := disagreeing(readings_i, n))}
        if not bad:
            if attempt:
                ctx.event("light_readings_retaken", f"The light readings {what} agreed once the ones that "
                          f"disagreed were replaced ({attempt} retakes).", show=False, retakes=attempt)
            return sets
        refused = ", ".join(names[i] for i in bad)
        ctx.event("link_fault", f"{link_name(ctx.bus)} corrupted light readings {what}: face {refused} "
                  "disagreed with its own repeats; reading again.", level="warning", show=False,
                  reason="link_fault", evidence={names[i]: describe(sets[i], idx) for i, idx in bad.items()},
                  attempt=attempt + 1)
        if attempt == MAX_RETAKES:
            break
        fresh = more(max(len(idx) for idx in bad.values()))
        for i, idx in bad.items():
            sets[i] = [r for j, r in enumerate(sets[i]) if j not in idx] + fresh[i][:len(idx)]
    raise link_fault(ctx.bus, f"corrupted the light readings {what} (face {refused} still disagreed with its "
                     f"own repeats after {MAX_RETAKES} retakes; a flickering lamp would do the same, so check "
                     "the lamp too)")


def log_panel_link_faults(ctx, controller) -> None:
    """Have every reply the light panel's link garbles (and the driver sent again) logged as a link fault."""

    def garbled(command: str, replies: list[str]) -> None:
        ctx.event("link_fault", f"the link to the {controller.name} garbled {len(replies)} repl"
                  f"{'y' if len(replies) == 1 else 'ies'} to '{command}'; sent again.", level="warning", show=False,
                  reason="link_fault", evidence=replies, command=command)

    controller.on_garbled = garbled
