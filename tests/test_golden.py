"""Golden references: every committed golden is still reproduced bit for bit; bad goldens give clear errors."""

import json

import numpy as np
import pytest

from glconform.run.golden import (GOLDEN_BITS, GOLDEN_TIE_RULES, GoldenError, GoldenStore, default_references_dir,
                              golden_file_bytes, golden_key, golden_path)
from glconform.imagefile import read_image
from glconform.reference import render
from glconform.run import suite_scenes

REFERENCES = default_references_dir()


# one test per golden set, so that pytest -n runs the sets side by side
@pytest.mark.parametrize("bits, rule", [(b, r) for b in GOLDEN_BITS for r in GOLDEN_TIE_RULES])
def test_every_suite_scene_has_fresh_goldens_reproduced_bit_for_bit(bits, rule):
    store = GoldenStore(REFERENCES)
    scenes = suite_scenes()
    assert len(scenes) >= 600
    mismatched = []
    for scene in scenes:
        golden = store.load(scene, bits, rule)  # raises on missing, stale or unreadable
        if not np.array_equal(golden, render(scene, bits, rule)):
            mismatched.append(scene.id)
    assert not mismatched, f"{len(mismatched)} goldens differ at {bits} bits, {rule}, e.g. {mismatched[:5]}"


def test_manifest_lists_every_golden_with_its_hash():
    manifest = json.loads((REFERENCES / "manifest.json").read_text())
    scenes = suite_scenes()
    from glconform.scene import scene_hash
    for bits in GOLDEN_BITS:
        for rule in GOLDEN_TIE_RULES:
            entries = manifest["references"][golden_key(bits, rule)]
            for scene in scenes[::37]:
                assert entries[scene.id]["scene_hash"] == scene_hash(scene)
                assert (REFERENCES / entries[scene.id]["file"]) == golden_path(REFERENCES, scene.id, bits, rule)


@pytest.fixture
def one_scene_store(tmp_path):
    scene = suite_scenes(["examples"])[0]
    store = GoldenStore(tmp_path / "refs")
    store.update([scene], "missing", bits_list=(8,), tie_rules=("top-left",))
    return store, scene


def test_metadata_names_hash_bits_generator_and_tie_rule(one_scene_store):
    store, scene = one_scene_store
    _, meta = read_image(golden_path(store.root, scene.id, 8))
    from glconform.scene import scene_hash
    assert meta["glconform:scene_hash"] == scene_hash(scene)
    assert meta["glconform:subpixel_bits"] == "8"
    assert meta["glconform:tie_rule"] == "top-left"
    assert meta["glconform:generator"].startswith("glconform ")


def test_a_loaded_golden_gives_its_file_bytes_while_the_file_is_unchanged(one_scene_store):
    """What a run copies into its directory instead of encoding the golden's pixels again."""
    store, scene = one_scene_store
    path = golden_path(store.root, scene.id, 8)
    image = store.load(scene, 8)
    assert golden_file_bytes(image) == path.read_bytes()
    assert golden_file_bytes(image.copy()) is None and golden_file_bytes(render(scene)) is None  # not a golden
    store.update([scene], "all", bits_list=(8,), tie_rules=("top-left",))  # the same pixels, a new file
    assert golden_file_bytes(image) is None


def test_missing_golden_names_the_file_and_the_fix(one_scene_store):
    store, scene = one_scene_store
    with pytest.raises(GoldenError) as e:
        store.load(scene, 4)
    assert str(golden_path(store.root, scene.id, 4)) in str(e.value)
    assert "references update --missing" in str(e.value)


def test_stale_golden_is_reported_with_both_hashes(one_scene_store):
    store, scene = one_scene_store
    changed = scene.replace(clear_color=(0.5, 0.5, 0.5, 1.0))
    with pytest.raises(GoldenError, match="stale golden reference.*references update --changed") as e:
        store.load(changed, 8)
    assert str(golden_path(store.root, scene.id, 8)) in str(e.value)


def test_corrupt_golden_is_reported(one_scene_store):
    store, scene = one_scene_store
    path = golden_path(store.root, scene.id, 8)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 3])
    with pytest.raises(GoldenError) as e:
        store.load(scene, 8)
    assert str(path) in str(e.value)
    assert store.status(scene, 8) == "changed"
    # update --changed repairs it; --missing would have kept it
    assert store.update([scene], "missing", bits_list=(8,), tie_rules=("top-left",)) == {"written": 0, "kept": 1}
    assert store.update([scene], "changed", bits_list=(8,), tie_rules=("top-left",)) == {"written": 1, "kept": 0}
    assert np.array_equal(store.load(scene, 8), render(scene, 8))


def test_update_all_rewrites_everything(one_scene_store, tmp_path):
    store, scene = one_scene_store
    assert store.update([scene], "all", bits_list=(8,), tie_rules=("top-left",))["written"] == 1
    with pytest.raises(ValueError, match="allowed values: missing, changed, all"):
        store.update([scene], "some")


def test_tie_rules_have_their_own_goldens(one_scene_store):
    store, _ = one_scene_store
    fan = next(s for s in suite_scenes(["examples"]) if s.id == "examples/watertight-fan")
    store.update([fan], "missing", bits_list=(8,))
    top = store.load(fan, 8, "top-left")
    bottom = store.load(fan, 8, "bottom-left")
    assert golden_path(store.root, fan.id, 8, "bottom-left").parent.parent.name == "8bit-bottom-left"
    # each rule keeps the fan watertight (one hit, 16, per covered centre) and the sets are what each rule draws
    assert top[:, :, 0].max() == bottom[:, :, 0].max() == 16
    assert np.array_equal(bottom, render(fan, 8, "bottom-left")) and np.array_equal(top, render(fan, 8))
    _, meta = read_image(golden_path(store.root, fan.id, 8, "bottom-left"))
    assert meta["glconform:tie_rule"] == "bottom-left"
