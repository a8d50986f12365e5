"""Scene files: validation errors name the file, the field and the allowed values; JSON round trip; hash."""

import json

import pytest

from glconform.cli import main
from glconform.scene import (Draw, Light, Lighting, Scene, SceneError, load_scene, save_scene, scene_from_dict,
                             scene_hash, scene_schema)

GOOD = {"id": "t/a", "width": 8, "height": 8, "draws": [{"mode": "lines", "positions": [[0, 0], [4, 4]]}]}


def bad(**changes):
    d = json.loads(json.dumps(GOOD))
    for key, value in changes.items():
        d[key] = value
    return d


@pytest.mark.parametrize("data,field,words", [
    (bad(widht=8), "widht", ["unknown key", "allowed keys", "width"]),
    (bad(width="8"), "width", ["expected an integer"]),
    (bad(width=0), "width", ["1 to 8192"]),
    (bad(height=9000), "height", ["1 to 8192"]),
    (bad(draws=[]), "draws", ["at least 1"]),
    (bad(draws=[{"mode": "quads", "positions": [[0, 0], [1, 1]]}]), "draws[0].mode",
     ["'quads'", "lines, line_strip, line_loop, triangles, triangle_strip, triangle_fan"]),
    (bad(draws=[{"mode": "lines", "positions": [[0, 0], [1, 1]], "colors": [[1, 1, 1, 1]]}]), "draws[0].colors",
     ["1 entries", "positions has 2"]),
    (bad(draws=[{"mode": "triangles", "positions": [[0, 0], [1, 1]]}]), "draws[0].positions", ["at least 3"]),
    (bad(draws=[{"mode": "lines", "positions": [[0, 0], [1, 1, 0, 1, 5]]}]), "draws[0].positions[1]",
     ["2 or 3 or 4 numbers"]),
    (bad(lighting={"lights": [{"index": 8}]}), "lighting.lights[0].index", ["0 to 7"]),
    (bad(lighting={"lights": [{"index": 0}, {"index": 0}]}), "lighting.lights[1].index", ["given twice"]),
    (bad(lighting={"front_material": {"shininess": 129}}), "lighting.front_material.shininess", ["[0, 128]"]),
    (bad(lighting={"lights": [{"index": 0, "spot_cutoff": 120}]}), "lighting.lights[0].spot_cutoff",
     ["[0, 90]", "exactly 180"]),
    (bad(lighting={"lights": [{"index": 0, "linear_attenuation": -1}]}), "lighting.lights[0].linear_attenuation",
     [">= 0"]),
    (bad(shade_model="phong"), "shade_model", ["smooth, flat"]),
    (bad(projection=[[1, 0, 0], [0, 1, 0], [0, 0, 1]]), "projection", ["4 rows"]),
])
def test_bad_scene_gives_one_clear_line(tmp_path, data, field, words):
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(data))
    with pytest.raises(SceneError) as e:
        load_scene(path)
    text = str(e.value)
    assert "\n" not in text
    assert text.startswith(f"{path}: {field}: "), text
    for w in words:
        assert w in text


def test_non_finite_numbers_are_rejected(tmp_path):
    path = tmp_path / "nan.json"
    path.write_text('{"id": "t", "width": 8, "height": 8, "draws": [{"mode": "lines", '
                    '"positions": [[0, 0], [NaN, 1]]}]}')
    with pytest.raises(SceneError, match="NaN is not finite"):
        load_scene(path)
    with pytest.raises(SceneError, match=r"draws\[0\].positions\[1\]\[0\]: inf is not finite"):
        scene_from_dict(bad(draws=[{"mode": "lines", "positions": [[0, 0], [float("inf"), 1]]}]))


def test_unreadable_and_invalid_json(tmp_path):
    with pytest.raises(SceneError, match="cannot read the file"):
        load_scene(tmp_path / "absent.json")
    broken = tmp_path / "broken.json"
    broken.write_text('{"id": "t",')
    with pytest.raises(SceneError, match=r"broken.json: .*not valid JSON.*line 1"):
        load_scene(broken)


def test_cli_reports_bad_scene_on_one_line(tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(bad(width=-3)))
    assert main(["render", str(path), "--out", str(tmp_path / "o.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"glconform: {path}: width: -3 is out of range; allowed: 1 to 8192"]


def test_round_trip_defaults_and_hash(tmp_path):
    scene = Scene(id="t/b", width=4, height=4, draws=(Draw("lines", ((0, 0, 0, 1), (1, 1, 0, 1))),),
                  lighting=Lighting(lights=(Light(index=0), Light(index=3))))
    path = tmp_path / "b.json"
    save_scene(scene, path)
    again = load_scene(path)
    assert again == scene
    # Table 2.10: light 0 diffuse/specular white, lights 1-7 black
    assert again.lighting.lights[0].diffuse == (1, 1, 1, 1)
    assert again.lighting.lights[1].specular == (0, 0, 0, 1)
    # the hash ignores the id and follows content
    assert scene_hash(scene) == scene_hash(scene.replace(id="other"))
    assert scene_hash(scene) != scene_hash(scene.replace(width=5))
    # short positions are padded as GL pads them: (x, y) -> (x, y, 0, 1)
    assert scene_from_dict(GOOD).draws[0].positions[1] == (4, 4, 0, 1)


def test_schema_lists_fields_and_enums(capsys):
    schema = scene_schema()
    assert schema["required"] == ["id", "width", "height", "draws"]
    assert schema["additionalProperties"] is False
    mode = schema["properties"]["draws"]["items"]["properties"]["mode"]
    assert mode["enum"] == ["lines", "line_strip", "line_loop", "triangles", "triangle_strip", "triangle_fan"]
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out)["title"].startswith("glconform scene")
