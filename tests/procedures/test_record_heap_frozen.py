"""The recording's loop runs with the heap frozen (gc.freeze before it, gc.unfreeze after): any collection
during the capture, a full one too, looks at the capture's own objects alone, not at the whole heap (numpy,
scipy, rich...), whose full collection stalled the loop for a third of the FIFO. The freeze, not a collection
before it (only the young generations are collected there now), is what keeps those stalls away."""

import gc

import procedures
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.record.descriptor import RecordOptions
from procedures.record.procedure import RecordCapture


def test_the_loop_runs_with_the_heap_frozen_and_unfrozen_after(tmp_path, monkeypatch):
    seen = {}
    loop = RecordCapture._loop

    def watched(self, ctx, start):
        seen["frozen"], seen["tracked"] = gc.get_freeze_count(), len(gc.get_objects())
        loop(self, ctx, start)

    monkeypatch.setattr(RecordCapture, "_loop", watched)
    setup, _ = emulated_setup(procedures.get("record"), load_profile(DEFAULT_PROFILE), tmp_path, seed=1,
                              options=RecordOptions(duration_s=0.5))
    result = execute(setup)
    assert result.outcome is Outcome.PASS
    # nearly every object the collector tracks was frozen when the loop began: a collection sees the rest alone
    assert seen["frozen"] > 20 * seen["tracked"] > 0
    assert gc.get_freeze_count() == 0  # unfrozen after the capture
