"""Scene loading, item access, `set` and validation errors, against the CLI's messages."""

import subprocess

import pytest

import saxum
from conftest import ROOT, SMALL_DEM


def test_load_reads_values_through_variants_and_lists():
    s = saxum.Scene.load(SMALL_DEM)
    assert s.name == "small-dem"
    assert s["method.young"] == 16e9
    assert s["method.Dem.young"] == 16e9
    assert s["specimen.count"] == 500
    assert s["stop.max_strain"] == 0.02
    assert s["effects.1.lambda"] == 0.4
    assert "method.young" in s and "method.nope" not in s
    with pytest.raises(KeyError, match="method.nope"):
        s["method.nope"]


def test_set_validates_and_the_resolved_scene_records_it():
    s = saxum.Scene.load(SMALL_DEM)
    s.set("method.young", 17e9).set("stop.max_steps", 1234)
    s["loading.rate"] = "Velocity(0.05)"
    assert s["method.young"] == 17e9
    assert s["stop.max_steps"] == 1234
    assert s["loading.rate"] == {"Velocity": 0.05}
    assert s.sets == ["method.young=17000000000.0", "stop.max_steps=1234", "loading.rate=Velocity(0.05)"]
    ron = s.to_ron()
    again = saxum.Scene.from_str(ron, name="resolved.ron")
    assert again.to_dict() == s.to_dict()


def test_a_refused_value_raises_scene_error_naming_field_and_value_and_keeps_the_scene():
    s = saxum.Scene.load(SMALL_DEM)
    with pytest.raises(saxum.SceneError) as e:
        s.set("method.young", -1.0)
    assert isinstance(e.value, ValueError)
    assert e.value.field == "method.Dem.young"
    assert "-1" in str(e.value) and str(SMALL_DEM) in str(e.value)
    assert e.value.line == 8
    with pytest.raises(saxum.SceneError, match="nope"):
        s.set("method.nope", 1)
    assert s.sets == [] and s["method.young"] == 16e9


def test_set_message_is_the_clis(cli):
    s = saxum.Scene.load(SMALL_DEM)
    with pytest.raises(saxum.SceneError) as e:
        s.set("stop.max_steps", 0.5)
    r = subprocess.run(
        cli + ["check", str(SMALL_DEM), "--set", "stop.max_steps=0.5"],
        capture_output=True,
        text=True,
    )
    assert r.returncode != 0
    assert str(e.value) in r.stderr.splitlines()


def test_every_bad_scene_raises_the_clis_located_error(cli):
    bad = sorted((ROOT / "tests" / "scenes" / "bad").glob("*.ron"))
    assert len(bad) > 20
    r = subprocess.run(cli + ["check"] + [str(p) for p in bad], capture_output=True, text=True)
    assert r.returncode != 0
    lines = set(r.stderr.splitlines())
    for p in bad:
        with pytest.raises(saxum.SceneError) as e:
            saxum.Scene.load(p)
        assert str(e.value) in lines, p
        assert e.value.file.startswith(str(p))


def test_from_str_locates_a_typo_by_line_and_column():
    text = SMALL_DEM.read_text().replace("stiffness_ratio", "stifness_ratio")
    with pytest.raises(saxum.SceneError) as e:
        saxum.Scene.from_str(text, name="typo.ron")
    assert e.value.file == "typo.ron"
    assert e.value.line == 9 and e.value.col > 0
    assert "stifness_ratio" in str(e.value)


def test_a_missing_file_is_a_scene_error():
    with pytest.raises(saxum.SceneError, match="cannot read the scene file"):
        saxum.Scene.load(ROOT / "no-such-scene.ron")


def test_check_returns_the_plausibility_warnings(cli):
    warn = sorted((ROOT / "tests" / "scenes" / "warn").glob("*.ron"))
    assert warn
    s = saxum.Scene.load(warn[0])
    w = s.check()
    assert w and w == s.warnings
    r = subprocess.run(cli + ["check", str(warn[0])], capture_output=True, text=True)
    for line in w:
        assert f"warning: {line}" in r.stderr


def test_values_that_are_not_scene_values_are_refused():
    s = saxum.Scene.load(SMALL_DEM)
    with pytest.raises(TypeError):
        s.set("method.young", {"a": 1})
