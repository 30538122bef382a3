"""What the hands are asked to do for the capture: hold the unit still, then turn it through everything, with
stops. A technician is asked once (:class:`fixtures.hands.ManualHands` shows the prompt); the emulated hands
get a script as long as the time-out: a still start, then tumbles with a still orientation between them, so
that the capture has both the sphere of field directions and the still moments that align the sensors."""

from __future__ import annotations

from typing import Any

from bench.run.answers import enter_only
from bench.run.operator import Prompt
from fixtures.hands import DEFAULT_TURN_S
from procedures.mag_calibration.analysis import MIN_MOMENTS

TUMBLE_S = 3.0  # one tumble of the emulated script
HOLD_S = 2.2  # then a still orientation this long (the detector keeps its middle: a 1 s window each side)


def start_motion(hands: Any, operator: Any, timeout_s: float, init_s: float) -> None:
    """Set the hands going: the manual ones by one prompt, the emulated ones by the whole script."""
    prompt = Prompt("tumble", f"Press Enter, hold the unit still for {init_s:g} s, then turn it slowly through "
                              "as many orientations as you can (every face up and down in turn, twisting as you "
                              "go), stopping to hold it still for a couple of seconds now and then; the capture "
                              f"ends by itself once the coverage is reached and the unit has been held still "
                              f"{MIN_MOMENTS} times, when you press Enter again, or after {timeout_s:g} s.",
                    answers=enter_only("when you are ready to hold the unit still and begin"))
    if not getattr(hands, "emulated", False):
        hands.tumble(timeout_s, operator, prompt)
        return
    hands.turn("z", 0.0, init_s + 0.5, operator, prompt)  # a turn by nothing: the still start
    scripted = init_s + 0.5
    while scripted < timeout_s:
        hands.tumble(TUMBLE_S)
        hands.new_orientation(HOLD_S)
        scripted += TUMBLE_S + HOLD_S + DEFAULT_TURN_S
