"""Per-process memos within a byte budget: BoundedMemo by key, ObjectMemo by the object a value came from.

A memo never evicts: a run meets its scenes in the same order per backend, where evicting the oldest would keep
none, so past the budget new values are simply not kept.

ObjectMemo keys by the object itself, not its value: hashing a lit scene's value costs as much as a small scene's
primitives. An entry goes when its object is freed (weakref.finalize), so the short-lived scenes the comparator
derives (a staging variant, a re-render under a plausible GL mistake) never fill the memo, and an id() is never
taken for another object's while its entry is there.
"""

from __future__ import annotations

import weakref


class BoundedMemo:
    """value = memo.get(key); memo.put(key, value, size): at most max_bytes of `size` held at once (None: no
    limit)."""

    def __init__(self, max_bytes: int | None = None):
        self.max_bytes = max_bytes
        self.bytes = 0
        self._held: dict[object, tuple[int, object]] = {}

    def __len__(self) -> int:
        return len(self._held)

    def __contains__(self, key) -> bool:
        return key in self._held

    def fits(self, size: int) -> bool:
        return self.max_bytes is None or self.bytes + size <= self.max_bytes

    def get(self, key):
        held = self._held.get(key)
        return None if held is None else held[1]

    def put(self, key, value, size: int = 0) -> None:
        if key in self._held or not self.fits(size):
            return
        self._held[key] = (size, value)
        self.bytes += size

    def forget(self, key) -> None:
        size, _ = self._held.pop(key, (0, None))
        self.bytes -= size


class ObjectMemo:
    """value = memo.get(obj, key); memo.put(obj, key, value, size), held while obj lives (BoundedMemo's budget)."""

    def __init__(self, max_bytes: int | None = None):
        self._memo = BoundedMemo(max_bytes)

    def __len__(self) -> int:
        return len(self._memo)

    @property
    def bytes(self) -> int:
        return self._memo.bytes

    def get(self, obj, key=()):
        return self._memo.get((id(obj), key))

    def put(self, obj, key, value, size: int = 0) -> None:
        entry = (id(obj), key)
        if entry in self._memo or not self._memo.fits(size):
            return
        try:
            weakref.finalize(obj, self._memo.forget, entry).atexit = False
        except TypeError:  # an object without weak references: nothing would tell when it goes, so keep nothing
            return
        self._memo.put(entry, value, size)
