"""Undo/redo for the user's edits (correspondence pairs, twists).

An edit is a pair of closures that call Session intent methods: ``do``
applies it, ``undo`` puts back what was there.  The UI records an edit
only after ``do`` succeeded, so a refused edit (an invalid pair) leaves the
history as it was.  Panels that drag a slider merge the whole drag into
one entry (``merge_key``).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Edit:
    label: str
    do: object
    undo: object
    merge_key: object = None


class History:
    """A linear undo stack with a redo branch that a new edit discards."""

    def __init__(self, limit: int = 500):
        self.limit = limit
        self._done: list[Edit] = []
        self._undone: list[Edit] = []

    def clear(self) -> None:
        self._done.clear()
        self._undone.clear()

    def push(self, label: str, do, undo, merge_key=None) -> None:
        """Record an edit that has just been applied."""
        top = self._done[-1] if self._done else None
        if merge_key is not None and top is not None and top.merge_key == merge_key:
            top.do = do          # keep the oldest undo, the newest do
            top.label = label
        else:
            self._done.append(Edit(label, do, undo, merge_key))
            del self._done[:-self.limit]
        self._undone.clear()

    def seal(self) -> None:
        """End merging: the next edit with the same key is a new entry."""
        if self._done:
            self._done[-1].merge_key = None

    @property
    def can_undo(self) -> bool:
        return bool(self._done)

    @property
    def can_redo(self) -> bool:
        return bool(self._undone)

    @property
    def undo_label(self) -> str | None:
        return self._done[-1].label if self._done else None

    @property
    def redo_label(self) -> str | None:
        return self._undone[-1].label if self._undone else None

    def undo(self) -> str | None:
        if not self._done:
            return None
        e = self._done.pop()
        try:
            e.undo()
        except BaseException:
            self._done.append(e)
            raise
        self._undone.append(e)
        return e.label

    def redo(self) -> str | None:
        if not self._undone:
            return None
        e = self._undone.pop()
        try:
            e.do()
        except BaseException:
            self._undone.append(e)
            raise
        self._done.append(e)
        return e.label

    def __len__(self) -> int:
        return len(self._done)
