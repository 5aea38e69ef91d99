"""Scene files: defaults, validation naming the key, round trip through TOML."""

from pathlib import Path

import pytest

from voxsinter.workflow.scene import (
    DEFAULT_SCENE,
    SCHEMA,
    SceneError,
    load_scene,
    quick_scene,
    scene_hash,
    scene_to_toml,
)

DATA = Path(__file__).resolve().parent.parent / "data"


def test_empty_scene_is_the_default():
    assert load_scene(None) == DEFAULT_SCENE
    assert load_scene("") == DEFAULT_SCENE
    assert load_scene({}) == DEFAULT_SCENE


def test_default_toml_spells_out_the_builtin_default():
    assert load_scene(DATA / "default.toml") == DEFAULT_SCENE


@pytest.mark.parametrize("name", ["default", "agglomerated", "lpr", "quick"])
def test_shipped_scenes_are_valid(name):
    s = load_scene(DATA / f"{name}.toml")
    assert set(s) == set(SCHEMA)


def test_every_key_has_a_default_and_round_trips():
    s = load_scene({"packing": {"n": 123}, "sintering": {"vv": [0.7, 0.8]}})
    assert load_scene(scene_to_toml(s)) == s
    assert all(k in s[sec] for sec in SCHEMA for k in SCHEMA[sec])


@pytest.mark.parametrize(
    ("scene", "key"),
    [
        ({"packing": {"nn": 5}}, "packing.nn"),
        ({"pack": {"n": 5}}, "[pack]"),
        ({"packing": {"n": "many"}}, "packing.n"),
        ({"packing": {"n": 0}}, "packing.n"),
        ({"packing": {"cv": -0.1}}, "packing.cv"),
        ({"packing": {"mean_overlap": 0.7}}, "packing.mean_overlap"),
        ({"sintering": {"vv": [0.8, 1.2]}}, "sintering.vv[1]"),
        ({"sintering": {"vv": [0.9, 0.8]}}, "sintering.vv"),
        ({"sintering": {"model": "magic"}}, "sintering.model"),
        ({"measures": {"spheres": ["mc", "bogus"]}}, "measures.spheres"),
        ({"measures": {"directions": 7}}, "measures.directions"),
        ({"measures": {"voxels": 8}}, "measures.voxels"),
        ({"outputs": {"tiff": "yes"}}, "outputs.tiff"),
        ({"scene": {"version": 99}}, "scene.version"),
    ],
)
def test_bad_values_name_the_key(scene, key):
    with pytest.raises(SceneError) as info:
        load_scene(scene)
    assert key in str(info.value)


def test_bad_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[packing\nn = 3")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(bad)
    with pytest.raises(SceneError, match="does not exist"):
        load_scene(tmp_path / "missing.toml")
    with pytest.raises(TypeError, match="scene"):
        load_scene(42)


def test_error_is_a_value_error_and_allowed_keys_listed():
    with pytest.raises(ValueError, match="allowed keys in \\[measures\\]: spheres"):
        load_scene({"measures": {"sphere": ["mc"]}})


def test_quick_scene_is_smaller_and_hash_tracks_changes():
    q = quick_scene(DEFAULT_SCENE)
    assert q["packing"]["n"] < DEFAULT_SCENE["packing"]["n"]
    assert q["measures"]["voxels"] < DEFAULT_SCENE["measures"]["voxels"]
    assert scene_hash(q) != scene_hash(DEFAULT_SCENE)
    assert scene_hash(load_scene(None)) == scene_hash(DEFAULT_SCENE)


def test_consistency_checks():
    with pytest.raises(SceneError, match="tessellation"):
        load_scene({"measures": {"voxels": 0}})
    with pytest.raises(SceneError, match="at least one"):
        load_scene({"measures": {"voxels": 0, "tessellation": False, "spheres": "none"}})


def test_readme_scene_table_is_current():
    from voxsinter.workflow.scene import scene_reference

    readme = (DATA.parent / "README.md").read_text()
    assert scene_reference() in readme, (
        "README scene table is stale: paste `voxsinter scene --reference`"
    )
