"""The MCAP run log: writing it, reading and checking it, verify, recover, replay, re-analysis and campaigns."""
