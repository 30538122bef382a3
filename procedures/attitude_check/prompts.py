"""What the attitude check asks at each pose, and the answers it reads.

The first time, the whole instruction; after a wrong placement a short one
with the attempt count (the warning before it said what was wrong). Enter means
"in place"; on the emulator 'pose NAME' sets the unit in another pose instead.
Anything else is refused (see :mod:`bench.run.answers`). After the configured
number of wrong placements, the choice six-position gives: retry, skip, end.
"""

from __future__ import annotations

import numpy as np

from bench.run.answers import Answers, enter_only, one_of
from bench.run.operator import Prompt
from fixtures.attitude_fixture import Pose

GO_ON_ANSWERS = one_of(("retry", "skip", "end"), "retry, skip or end (Enter ends the run), or abort")


def pose_answers(poses: tuple[Pose, ...], emulated: bool) -> Answers:
    """Enter; on the emulator also 'pose NAME' (or NAME) for one of the poses, which sets the unit there."""
    if not emulated:
        return enter_only("when the unit is in place")
    names = {p.name.lower(): p.name for p in poses}

    def read(text: str) -> str | None:
        words = " ".join(text.lower().split())
        name = names.get(words.removeprefix("pose ").strip()) if words != "pose" else None
        return None if name is None else f"pose {name}"

    return Answers(read, "nothing and press Enter when the unit is in place, 'pose NAME' to set it in another "
                         f"pose ({', '.join(p.name for p in poses)}), or abort to stop the run")


def up_face(pose: Pose) -> str:
    """The body face that points up in ``pose``, in ASCII ('-X'), as six-position prints its positions."""
    up = pose.up_body
    axis = int(np.argmax(np.abs(up)))
    return ("+" if up[axis] > 0 else "-") + "XYZ"[axis]


def placement_prompt(pose: Pose, number: int, poses: tuple[Pose, ...], attempt: int, tries: int,
                     emulated: bool) -> Prompt:
    """``attempt`` counts every placement of the pose; the prompt counts them afresh after a retry."""
    side = up_face(pose)
    round_attempt = (attempt - 1) % tries + 1
    reask = f"Pose {number} of {len(poses)} ({pose.name})" + (
        f", attempt {round_attempt} of {tries}" if round_attempt > 1 else "")
    if round_attempt == 1:  # the first placement, and the first after a retry
        text = (f"Pose {number} of {len(poses)} ({pose.name}): set the unit on the fixture {pose.description}, so "
                f"that its {side} face points up, and let go. Press Enter when it is in place.")
    else:
        text = f"{reask}: set it {pose.description}, {side} face up, and press Enter when it is in place."
    if emulated:
        text += " (Emulator: type 'pose NAME' to set it in another pose instead.)"
    return Prompt("placement", text, default="", context={"pose": pose.name, "number": number, "attempt": attempt},
                  answers=pose_answers(poses, emulated), reask=reask)


def go_on_prompt(pose: Pose, placements: int, done: str) -> Prompt:
    """After ``placements`` wrong ones: try five more, go on without this pose, or end the run (Enter)."""
    text = (f"The unit was not found in pose {pose.name} after {placements} placements ({done}). Type retry to "
            "try this pose again, skip to go on with the other poses (the skipped one counts as undetermined, so "
            "the run fails unless the limits allow one), or end to stop the run here; Enter ends it.")
    return Prompt("go_on", text, default="end", context={"pose": pose.name, "placements": placements},
                  answers=GO_ON_ANSWERS, reask=f"Pose {pose.name}: retry, skip or end")
