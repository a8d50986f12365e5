"""glconform.objectmemo: a value is kept while the object it was computed from lives, within the byte budget."""

from __future__ import annotations

import gc

from glconform.objectmemo import ObjectMemo
from glconform.reference.geometry import window_primitives
from glconform.scene import Draw, Scene


class Thing:
    pass


def test_a_value_lives_as_long_as_its_object_and_no_longer():
    memo = ObjectMemo()
    a, b = Thing(), Thing()
    memo.put(a, "k", "value of a", size=10)
    assert memo.get(a, "k") == "value of a" and memo.get(a, "other") is None and memo.get(b, "k") is None
    assert memo.bytes == 10
    del a
    gc.collect()
    assert memo.bytes == 0 and len(memo) == 0  # freed with its object: a new object at that id finds nothing


def test_past_the_budget_new_values_are_not_kept():
    memo = ObjectMemo(max_bytes=15)
    a, b = Thing(), Thing()
    memo.put(a, (), 1, size=10)
    memo.put(b, (), 2, size=10)
    assert memo.get(a) == 1 and memo.get(b) is None and memo.bytes == 10


def test_an_object_without_weak_references_is_not_kept():
    memo = ObjectMemo()
    memo.put(7, (), "seven")  # an int: no weak references, so nothing would ever drop the entry
    assert memo.get(7) is None and memo.bytes == 0


def test_primitives_are_shared_by_object_and_read_only():
    scene = Scene(id="memo/one", width=8, height=8, draws=(Draw("triangles", ((-1, -1, 0), (1, -1, 0), (0, 1, 0))),))
    first = window_primitives(scene, 8)
    assert window_primitives(scene, 8) is first  # the same object: computed once
    assert window_primitives(scene, 4) is not first
    equal = Scene(id="memo/one", width=8, height=8, draws=scene.draws)
    again = window_primitives(equal, 8)  # an equal scene of its own: computed for it, the same values
    assert again is not first and (again[1].vertices == first[1].vertices).all()
    assert not first[1].vertices.flags.writeable
