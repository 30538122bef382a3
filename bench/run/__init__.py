"""Running a procedure: the runner, its context and records, the clock, the operator, run folders.

Also the assembly of a run (:mod:`bench.run.session`) on the emulated bench or a station.
"""
