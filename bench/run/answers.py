"""What a prompt accepts, and the bench's reading of what the technician typed.

An answer the bench cannot read is never taken as Enter: the operator refuses
it in one sentence that says what can be typed, and asks again. What a
grammar reads comes back in the bench's own words (a position as its key,
``-Y up``), so the fixture and the log see one spelling however it was typed.
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from bench.errors import OperatorAbort

ABORT_WORDS = {"abort", "quit", "q", "stop"}

# Dashes a keyboard, a word processor or the bench's own Table 1 may give for a minus sign.
_MINUS_SIGNS = str.maketrans({"\u2212": "-", "\u2013": "-", "\u2014": "-", "\u2010": "-", "\u2011": "-"})
_SIGNED_AXIS = re.compile(r"^([+-]?)([xyz])([+-]?)$")


@dataclass(frozen=True)
class Answers:
    """A prompt's grammar: ``read`` gives the answer in the bench's words, or None when the text is not one;
    ``can_type`` ends the sentence "type ..." of a refusal (what the technician may type, Enter included);
    ``not_yet`` gives the sentence refusing an answer that is understood but not allowed yet (then asked
    again like any refused answer), or None to take it."""

    read: Callable[[str], str | None]
    can_type: str
    # an answer the bench reads but will not take now ("done" before enough is done): its refusal sentence
    not_yet: Callable[[str], str | None] | None = None


def signed_axis(text: str) -> str | None:
    """'+Z', '-z', 'z-', '−Y', 'minus y', 'negative y', 'Minus Y up', '-Yup', '-Y UP.', 'x' (plus) ... as '+Z' or
    '-Y'; None for anything else ('−y−' gives two signs: refused). NFKC first, so full-width forms ('－Ｙ') read."""
    t = unicodedata.normalize("NFKC", text).translate(_MINUS_SIGNS).lower().strip().rstrip(".").strip()
    t = re.sub(r"\s*up$", "", t).strip()
    t = re.sub(r"\b(minus|negative)\b", "-", t)
    t = re.sub(r"\b(plus|positive)\b", "+", t)
    t = t.replace(" ", "")
    match = _SIGNED_AXIS.match(t)
    if match is None or (match.group(1) and match.group(3)):
        return None
    sign = match.group(1) or match.group(3) or "+"
    return sign + match.group(2).upper()


def enter_only(meaning: str) -> Answers:
    """A prompt whose only answer is Enter (``meaning``: "when the unit is in place")."""
    return Answers(lambda text: None, f"nothing and press Enter {meaning}, or abort to stop the run")


def one_of(words: Iterable[str], can_type: str) -> Answers:
    """A choice among ``words`` (case and surrounding spaces free), read as the word itself."""
    by_lower = {w.lower(): w for w in words}
    return Answers(lambda text: by_lower.get(" ".join(text.lower().split())), can_type)


def take(answers: Answers | None, default: str, line: str) -> tuple[str | None, str]:
    """(the answer, "") for a line the bench can read, (None, the refusal sentence) for one it cannot.

    Enter (an empty line) is the prompt's default; an abort word raises OperatorAbort; with no grammar any
    text is an answer (a serial number)."""
    answer = line.strip()
    if answer.lower() in ABORT_WORDS:
        raise OperatorAbort(f"the technician typed '{answer}'")
    if not answer:
        return default, ""
    if answers is None:
        return answer, ""
    refusal = answers.not_yet(answer) if answers.not_yet is not None else None
    if refusal:
        return None, refusal
    read = answers.read(answer)
    if read is not None:
        return read, ""
    shown = answer if len(answer) <= 40 else answer[:39] + "…"
    return None, f"The bench cannot read '{shown}' here: type {answers.can_type}."
