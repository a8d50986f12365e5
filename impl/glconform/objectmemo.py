"""Values computed from an object (a scene), kept per process for as long as that object lives.

Keyed by the object itself, not its value: hashing a lit scene's value costs as much as a small scene's
primitives. An entry goes when its object is freed (weakref.finalize), so the short-lived scenes the comparator
derives (a staging variant, a re-render under a plausible GL mistake) never fill the memo, and an id() is never
taken for another object's while its entry is there.
"""

from __future__ import annotations

import weakref


class ObjectMemo:
    """value = memo.get(obj, key); memo.put(obj, key, value, size): at most max_bytes of `size` held at once
    (None: no limit); past it new values are not kept (a run meets its scenes in the same order per backend, where
    evicting the oldest would keep none)."""

    def __init__(self, max_bytes: int | None = None):
        self.max_bytes = max_bytes
        self.bytes = 0
        self._held: dict[tuple[int, object], tuple[int, object]] = {}

    def get(self, obj, key=()):
        held = self._held.get((id(obj), key))
        return None if held is None else held[1]

    def put(self, obj, key, value, size: int = 0) -> None:
        if self.max_bytes is not None and self.bytes + size > self.max_bytes:
            return
        entry = (id(obj), key)
        if entry in self._held:
            return
        try:
            weakref.finalize(obj, self._forget, entry).atexit = False
        except TypeError:  # an object without weak references: nothing would tell when it goes, so keep nothing
            return
        self._held[entry] = (size, value)
        self.bytes += size

    def _forget(self, entry) -> None:
        size, _ = self._held.pop(entry, (0, None))
        self.bytes -= size
