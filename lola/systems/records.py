"""Run records kept in a system's Context: an append-only log that is a value.

A system that records what it did (its results, timings, events) keeps a
:class:`RecordLog` in an abstract state and offers it on an output port; appending in an
update makes a new log that shares the old one, so keeping and copying it is O(1) and
each Context (each simulation) has its own records.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any


class RecordLog:
    """An immutable log of records, oldest first. ``log.append(r)`` returns the longer
    log; ``list(log)`` the records."""

    __slots__ = ("_last", "_previous", "_length")

    def __init__(self) -> None:
        self._last: Any = None
        self._previous: RecordLog | None = None
        self._length = 0

    def append(self, record: Any) -> RecordLog:
        log = RecordLog()
        log._last, log._previous, log._length = record, self, self._length + 1
        return log

    def __len__(self) -> int:
        return self._length

    def __iter__(self) -> Iterator[Any]:
        records = []
        node = self
        while node._length:
            records.append(node._last)
            node = node._previous
        return reversed(records)

    def __copy__(self) -> RecordLog:
        return self  # immutable: Drake's copies of the state share it

    def __deepcopy__(self, memo) -> RecordLog:
        return self


EMPTY_LOG = RecordLog()
