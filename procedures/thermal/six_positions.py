"""The six-position round of a thermal set point, on an automated jig.

At each set point, once the die has soaked and the first position's capture (the fixed pose's, which the gyro
and the magnetometer fits use as before) is taken, the jig turns the unit to the other five positions of seed
Table 1 in turn; at each the bench waits until the unit is still (:func:`procedures.imu_stream.wait_until_still`),
checks that the accelerometer sees the position commanded, and captures ``Settings.six_position_capture_s`` of
samples. The six positions' mean raw counts are then fitted with the seed's 12-parameter calibration
(:func:`procedures.thermal.analysis.six_position_result`), which gives the zero-g offsets and the sensitivities
at that set point. What re-analysis needs (each position's mean counts, its expected reading, the scale) is
logged in the set point's ``setpoint_done`` event, under ``six_position``. Before the next set point's soak the
jig turns the unit back to the first position, so that every fixed-pose capture is taken in the same pose.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bench.analysis.six_position import POSITIONS, Position
from bench.analysis.stillness import detect_orientation
from bench.errors import HardwareError
from procedures.imu_stream import wait_until_still
from procedures.thermal.analysis import six_position_result


class SixPositionRound:
    """The round's moves and captures, on the thermal procedure's stream and the run's automated jig
    (``ctx.fixture``: bench.devices.fixture_capabilities.AutomatedJig)."""

    def __init__(self, procedure):
        self.procedure = procedure  # procedures.thermal.procedure.ThermalCharacterisation
        self.at: Position | None = None  # where the jig holds the unit now

    def check_orientation(self, seen, commanded: Position) -> None:
        """The accelerometer must see the position the jig was told to set: else the unit is mounted otherwise
        than the jig assumes, and every position after would be another."""
        if seen.position is not commanded:
            found = "no position" if seen.position is None else seen.position.key
            raise HardwareError(f"the automated jig was told to set the unit {commanded.key}, but the accelerometer "
                                f"reads {found} ({seen.tilt_deg:.0f}° from {seen.nearest.key}): mount the unit on the "
                                "jig as its drawing shows, and run again")
        self.at = commanded

    def _move(self, ctx, position: Position) -> None:
        ctx.fixture.move_to(position)
        ctx.fixture_state(position.key, 1, position.key, note="automated jig")
        self.at = position

    def return_to_first(self, ctx) -> None:
        """Back to the first position (where the soak and the fixed-pose capture are), when the jig is elsewhere."""
        first = self.procedure.position
        if self.at is not first:
            self._move(ctx, first)

    def _capture_at(self, ctx, point, position: Position) -> dict[str, Any]:
        p = self.procedure
        s = p.settings
        label = f"{point.label}, {position.key}"
        self._move(ctx, position)
        p.stream.start()
        try:
            mean_g = wait_until_still(ctx, p.stream, label, s.stillness_window_s, s.stillness, s.still_timeout_s)
        finally:
            p.stream.stop()
        seen = detect_orientation(mean_g, s.orientation_tolerance_deg)
        self.check_orientation(seen, position)
        means, _ = p.stream_means(label, s.six_position_capture_s, magnetometer=False)
        return {"position": position.key, "expected_g": list(position.expected_g),
                "accel_counts": means["accel_counts"], "samples": means["samples"], "die_c": means["die_c"]}

    def take(self, ctx, point, first_counts: list[float], first: dict[str, Any]) -> dict[str, Any]:
        """The six positions at this set point (the first from its fixed-pose capture), and their calibration."""
        p = self.procedure
        positions = [{"position": p.position.key, "expected_g": list(p.position.expected_g),
                      "accel_counts": first_counts, "samples": first["samples"], "die_c": first["die_c"]}]
        positions += [self._capture_at(ctx, point, q) for q in POSITIONS if q is not p.position]
        lsb_per_g = float(p.imu.config.accel_lsb_per_g)
        weights = np.array([q["samples"] for q in positions], dtype=float)
        die_c = float(np.average([q["die_c"] for q in positions], weights=weights))
        result = {"lsb_per_g": lsb_per_g, "die_c": die_c, "positions": positions,
                  **six_position_result(positions, lsb_per_g)}
        ctx.event("six_position_done", f"Six positions at {point.label}: zero-g offsets "
                  f"{', '.join(f'{v:+.2f}' for v in result['zero_g_offset_mg'])} mg, sensitivity errors "
                  f"{', '.join(f'{v:+.3f}' for v in result['sensitivity_error_pct'])} %.", show=False,
                  zero_g_offset_mg=result["zero_g_offset_mg"], sensitivity_error_pct=result["sensitivity_error_pct"])
        return result
