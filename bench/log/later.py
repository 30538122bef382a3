"""Messages a log encodes later: how the hot paths hand a message's raw fields to whatever log they write to.

A RunLog's :meth:`~bench.log.runlog.RunLog.write_later` takes an encoder's handle and the fields, and encodes
them now or in its separate writer process (:mod:`bench.log.writer_process`); a log without it (a test's, a
tool's) gets the message encoded here, through its ``write_encoded``.
"""

from __future__ import annotations


def later_writer(log):
    """``(handle, write)`` for ``log``: ``handle(encoder)`` is what ``write(topic, time_s, that, args)`` takes to
    log the message ``encoder.encode(*args)`` of ``time_s``."""
    later = getattr(log, "write_later", None)
    if later is not None:
        return log.handle_for, later

    def write(topic, time_s, encoder, args):
        log.write_encoded(topic, (time_s,), (encoder.encode(*args),))
    return _itself, write


def _itself(encoder):
    return encoder
