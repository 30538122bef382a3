"""``bench log export``'s rows: a topic's messages as CSV (one column per field) or JSON lines.

A CSV's header cannot grow once written, and the messages of one topic do not
all carry the same fields (an event's ``fields`` differ by event; a sun
estimate's ``faces_used`` lists as many faces as were lit). So the messages are
read twice: once for the header, the union of every message's fields in the
order they first appear, a list's indexed columns kept together
(``faces_used.0``, ``faces_used.1``, ...): no field of any message is dropped,
and a list stays whole, one column per index any message has; then for the rows
(a ten-minute log at 1 kHz is too big to hold in memory flattened).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Iterable
from typing import Any

TIME_COLUMN = "log_time_ns"
PUBLISH_COLUMN = "publish_time_ns"  # the sample's time, which the log commands add beside the log time


def flatten(message: Any, prefix: str = "", empty_lists: set[str] | None = None) -> dict[str, Any]:
    """One message as {dotted field name: value}: objects dotted through, a list of scalars one column per
    index, a list holding objects or lists one column of JSON. An empty list is one empty column under its
    own name, noted in ``empty_lists`` (dropped from the header if another message gives it indexes)."""
    if isinstance(message, dict):
        out: dict[str, Any] = {}
        for k, v in message.items():
            out.update(flatten(v, f"{prefix}{k}.", empty_lists))
        return out
    name = prefix[:-1]
    if isinstance(message, list) and all(not isinstance(v, (dict, list)) for v in message):
        if not message:
            if empty_lists is not None:
                empty_lists.add(name)
            return {name: ""}
        return {f"{prefix}{i}": v for i, v in enumerate(message)}
    return {name: json.dumps(message) if isinstance(message, list) else message}


def _family(key: str) -> str:
    """``faces_used.2`` -> ``faces_used``: the columns of one list share a family; any other key is its own."""
    head, _, last = key.rpartition(".")
    return head if head and last.isdigit() else key


def _index(key: str) -> int:
    return int(key.rpartition(".")[2]) if _family(key) != key else -1


def union_header(rows: Iterable[dict[str, Any]], empty_lists: set[str]) -> list[str]:
    """Every key of every row, in first-seen order, a list's new index placed after that list's last column."""
    header: list[str] = []
    seen: set[str] = set()
    for row in rows:
        for key in row:
            if key in seen:
                continue
            seen.add(key)
            family = _family(key)
            spots = [i for i, k in enumerate(header) if _family(k) == family and family != k and
                     _index(k) < _index(key)]
            header.insert(spots[-1] + 1 if spots else len(header), key)
    listed = {_family(k) for k in header if _family(k) != k}
    return [k for k in header if not (k in empty_lists and k in listed)]


def write_rows(out, rows: Callable[[], Iterable[tuple[int, dict[str, Any]]]], fmt: str) -> int:
    """Write the (log time ns, message) rows ``rows()`` gives as ``fmt`` ("csv" or "jsonl"); the number of
    messages written. A CSV reads the rows twice (``rows`` is called once more): the header first, from every
    message, then the rows, so a long log is never held in memory."""
    count = 0
    if fmt == "jsonl":
        for t, m in rows():
            out.write(json.dumps({TIME_COLUMN: t, **m}) + "\n")
            count += 1
        return count
    empty_lists: set[str] = set()
    messages = [0]

    def flattened():
        for t, m in rows():
            messages[0] += 1
            yield {TIME_COLUMN: t, **flatten(m, empty_lists=empty_lists)}

    header = union_header(flattened(), empty_lists)
    if not messages[0]:  # no message: the times' header alone, so a reader sees an empty table, not a broken file
        csv.writer(out).writerow([TIME_COLUMN, PUBLISH_COLUMN])
        return 0
    writer = csv.DictWriter(out, fieldnames=header, extrasaction="ignore")
    writer.writeheader()
    for t, m in rows():
        writer.writerow({TIME_COLUMN: t, **flatten(m)})
        count += 1
    return count
