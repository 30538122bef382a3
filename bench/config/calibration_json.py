"""Reading and writing a calibration.json as JSON: the one loader every calibration reader goes through, and
the writer that keeps the file readable by a person (µT, g⁻¹ as they are) yet safe on a terminal."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from bench.config.tomlconfig import read_config_file
from bench.errors import ConfigError

# controls (C0 are escaped by json already; DEL and C1 are not), format characters such as bidi overrides,
# line and paragraph separators, and surrogates: what must not reach a reader's terminal or editor raw
_UNREADABLE = re.compile("[\u007f-\u009f\u00ad\u061c\u180e\u200b-\u200f\u2028-\u202e\u2060-\u206f"
                         "\ufeff\ufff9-\ufffb\ud800-\udfff]")

RUN_KEYS = ("dut", "procedure", "run_outcome", "created", "software", "log")  # a calibration.json's run, not sections


def load_document(path: Path) -> dict:
    """The file as a JSON object; anything else is refused in one sentence."""
    text = read_config_file(path, "calibration")
    try:
        doc = json.loads(text.decode("utf-8"), object_pairs_hook=_unique_keys)
    except _DuplicateKey as exc:
        raise ConfigError(f"the calibration file {path} holds the key {json.dumps(exc.key)} twice in one object, "
                          "so which one is meant cannot be told: keep one and run again") from None
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ConfigError(f"the calibration file {path} is not readable JSON ({exc}): give a calibration.json "
                          "written by the bench") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"the calibration file {path} is not a JSON object: give a calibration.json written by "
                          "the bench")
    return doc


class _DuplicateKey(ValueError):
    def __init__(self, key: str):
        super().__init__(key)
        self.key = key


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict:
    """A JSON object as a dict, refusing a key given twice: json.loads keeps the last silently, and a file with
    two "accel" sections had its second applied without a word."""
    out: dict = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out


def read_document(path: str | Path) -> dict:
    """A calibration.json as a JSON object, whatever sections it holds (a run that carries them through)."""
    return load_document(Path(path))


def _escape(match: re.Match) -> str:
    return "".join(f"\\u{unit:04x}" for unit in _utf16_units(match.group(0)))


def _utf16_units(char: str) -> list[int]:
    data = char.encode("utf-16-be", "surrogatepass")
    return [int.from_bytes(data[i:i + 2], "big") for i in range(0, len(data), 2)]


def readable_json(doc: dict[str, Any]) -> str:
    """``doc`` as UTF-8 JSON a person can read (µT, g⁻¹ as they are, not \\u escapes), except the characters
    that are invisible or control a terminal (a serial from a scanner or a log may hold them) and lone
    surrogates, which stay escaped. Readers take both forms alike, so older, all-escaped files still load."""
    text = json.dumps(doc, indent=2, ensure_ascii=False)
    return _UNREADABLE.sub(_escape, text) + "\n"
