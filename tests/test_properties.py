"""Properties, validation, events, binding and the type registry."""

from __future__ import annotations

import numpy as np
import pytest

import zora
from zora.core import registry


class Beam(zora.Component, type_name="test.Beam"):
    length = zora.Property("float", 3.0, unit="m", min=0.1, max=30.0, doc="span")
    count = zora.Property("int", 2, min=1, max=10)
    braced = zora.Property("bool", False)
    profile = zora.Property("choice", "HEA", choices=("HEA", "HEB", "IPE"))
    axis = zora.Property("vec3", (0, 0, 1), unit="m")
    label_text = zora.Property("str", "beam", saved=False)


def test_defaults_and_metadata():
    beam = Beam()
    assert beam.length == 3.0 and beam.count == 2 and beam.braced is False
    assert np.array_equal(beam.axis, [0.0, 0.0, 1.0])
    meta = Beam.properties()["length"]
    assert (meta.unit, meta.min, meta.max, meta.doc) == ("m", 0.1, 30.0, "span")
    assert not Beam.properties()["label_text"].saved
    assert list(Beam.properties())[:2] == ["name", "length"]


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [
        ("length", "long", "expected a number"),
        ("length", 0.0, "below the minimum"),
        ("length", 31.0, "above the maximum"),
        ("length", float("nan"), "finite"),
        ("length", True, "expected a number"),
        ("count", 2.5, "expected an integer"),
        ("count", 11, "above the maximum"),
        ("braced", 1, "true or false"),
        ("profile", "W", "is not one of"),
        ("axis", (1, 2), "expected 3 numbers"),
        ("axis", (1, 2, float("inf")), "finite"),
    ],
)
def test_validation_errors_name_component_property_and_reason(name, value, reason):
    beam = Beam(name="b1")
    before = getattr(beam, name)
    with pytest.raises(ValueError, match=reason) as info:
        setattr(beam, name, value)
    assert f"Beam 'b1'.{name}" in str(info.value)
    after = getattr(beam, name)
    assert np.array_equal(after, before)  # nothing changed


def test_unknown_attribute_raises_with_suggestion():
    beam = Beam()
    with pytest.raises(AttributeError, match="did you mean 'length'"):
        beam.lenght = 4.0
    with pytest.raises(TypeError, match="no property 'colour'"):
        Beam(colour="red")


def test_vectors_are_returned_read_only():
    beam = Beam()
    with pytest.raises(ValueError, match="read-only"):
        beam.axis[0] = 5.0
    beam.axis = (1, 0, 0)
    assert np.array_equal(beam.axis, [1, 0, 0])


def test_change_events_fire_once_per_real_change():
    beam = Beam()
    seen = []
    sub = beam.observe("length", seen.append)
    beam.length = 4.0
    beam.length = 4.0  # same value: no event
    beam.count = 3  # other property: no event
    assert [(c.name, c.old, c.new) for c in seen] == [("length", 3.0, 4.0)]
    sub.cancel()
    beam.length = 5.0
    assert len(seen) == 1
    everything = []
    beam.observe("*", everything.append)
    beam.count = 4
    beam.braced = True
    assert [c.name for c in everything] == ["count", "braced"]
    with pytest.raises(AttributeError):
        beam.observe("nope", print)


def test_bind_keeps_target_in_step_with_transform():
    source, target = Beam(), Beam()
    binding = zora.bind(source, "length", target, "length", transform=lambda v: v / 2)
    assert target.length == 1.5
    source.length = 10.0
    assert target.length == 5.0
    binding.unbind()
    source.length = 8.0
    assert target.length == 5.0


def test_the_clock_is_observed_and_bound_like_any_property():
    """A step advances time and step_count with change events, so a binding to the
    model's time follows the run (a component animated by time, say)."""
    model = zora.Model(dt=0.01)
    model.add(zora.Particle())
    beam = model.add(Beam())
    seen = []
    model.observe("step_count", lambda c: seen.append((c.old, c.new)))
    zora.bind(model, "time", beam, "length", transform=lambda t: 1.0 + t)
    model.run(3)
    assert seen == [(0, 1), (1, 2), (2, 3)]
    assert beam.length == pytest.approx(1.03) and model.time == pytest.approx(0.03)


def test_bind_cycle_terminates():
    a, b = Beam(), Beam()
    zora.bind(a, "length", b, "length")
    zora.bind(b, "length", a, "length")
    a.length = 7.0
    assert a.length == b.length == 7.0


def test_group_members_follow_a_group_property():
    class Frame(zora.Group, type_name="test.Frame"):
        span = zora.Property("float", 2.0, unit="m", min=0.1)

    frame = Frame()
    first = frame.add(Beam())
    frame.bind_members("span", "length", transform=lambda v: v * 2)
    late = frame.add(Beam())  # members added later follow too
    assert first.length == late.length == 4.0
    frame.span = 3.0
    assert first.length == late.length == 6.0


def test_registry_maps_names_to_classes_and_rejects_clashes():
    assert registry.lookup("test.Beam") is Beam
    assert registry.lookup("zora.Particle") is zora.Particle
    with pytest.raises(KeyError, match="unknown component type"):
        registry.lookup("nobody.Nothing")
    with pytest.raises(TypeError, match="already used"):
        class Other(zora.Component, type_name="test.Beam"):
            pass


def test_group_add_remove_find_and_version():
    g = zora.Group("g")
    inner = g.add(zora.Group("inner"))
    beam = inner.add(Beam(name="b"))
    assert g.find("b") is beam and g.find("inner/b") is beam and g.find("x") is None
    version = g.version
    inner.remove(beam)
    assert g.version > version and beam.removed
    with pytest.raises(ValueError, match="cannot be reused"):
        inner.add(beam)
    other = zora.Group("other")
    b2 = other.add(Beam())
    with pytest.raises(ValueError, match="already a member"):
        inner.add(b2)


class Range(zora.Component, type_name="test.Range"):
    """A component with a rule between two properties."""

    low = zora.Property("float", 0.0)
    high = zora.Property("float", 1.0)

    def _check(self, name, value):
        v = {**self._values, name: value}
        if v["low"] > v["high"]:
            raise ValueError(f"{self.label}: low must not exceed high")


def test_rules_between_properties_refuse_and_change_nothing():
    r = Range(low=0.5, high=2.0)  # the constructor sees the values together
    with pytest.raises(ValueError, match="low must not exceed high"):
        r.low = 3.0
    with pytest.raises(ValueError, match="low must not exceed high"):
        r.set_properties(low=2.5, high=2.2)
    assert (r.low, r.high) == (0.5, 2.0)  # neither was changed
    r.set_properties(low=3.0, high=4.0)  # moved together: fine
    assert (r.low, r.high) == (3.0, 4.0)
    with pytest.raises(ValueError, match="low must not exceed high"):
        Range(low=5.0)


def test_the_twister_refuses_a_smallest_column_above_the_largest(tmp_path, capsys):
    from zora.apps.catalog import build_model
    from zora.cli import main

    _, model = build_model("twister")
    swarm = model.find("swarm")
    with pytest.raises(ValueError, match=r"min_diameter .* must not exceed max_diameter"):
        swarm.min_diameter = 2.0
    assert main(["run", "twister", "--set", "swarm.min_diameter=2", "--steps", "1"]) == 2
    assert "must not exceed max_diameter" in capsys.readouterr().err
    # moved together on the command line: accepted
    _, model = build_model("twister", {"swarm.min_diameter": "1.0",
                                       "swarm.max_diameter": "1.5"})
    assert (model.find("swarm").min_diameter, model.find("swarm").max_diameter) == (1.0, 1.5)
    # a file that breaks the rule is refused by the reader with its line
    path = tmp_path / "t.xml"
    zora.save(model, path)
    text = path.read_text().replace('min_diameter="1.0"', 'min_diameter="1.8"')
    path.write_text(text)
    with pytest.raises(zora.FileFormatError, match=r"t\.xml:\d+: .*must not exceed"):
        zora.load(path)


def test_an_edge_length_the_mesher_can_no_longer_use_is_refused():
    from zora.apps.quadmesher import quadmesher

    model = quadmesher(edge_length=0.5)
    mesher = model.find("mesher")
    with pytest.raises(ValueError, match="must lie in"):
        mesher.edge_length = 5.0  # longer than the sphere's radius
    mesher.edge_length = 0.45  # while it grows the new length acts
    mesher.set_property("full_size_at", 0.0)  # as if the edit window were long over
    model.set_property("time", mesher.planes_after + mesher.edit_time + 1.0)
    with pytest.raises(ValueError, match="cannot change now"):
        mesher.edge_length = 0.4
    assert mesher.edge_length == 0.45


class Survey(zora.Component, type_name="test.Survey"):
    """A user's component with bulk state and no file or GUI code of its own."""

    points = zora.Property("array", shape=(None, 3), unit="m", doc="surveyed points")
    loads = zora.Property("array", shape=(None,), unit="N", min=0.0, doc="load per point")
    marked = zora.Property("array", dtype="bool", shape=(None,), doc="points to check")
    codes = zora.Property("array", dtype="int64", shape=(None, 2), min=0, doc="codes")


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [
        ("points", [[0.0, 1.0]], "expected shape (N x 3), got (1, 2)"),
        ("points", [[0.0, np.nan, 1.0]], "finite"),
        ("loads", [1.0, -2.0], "value -2.0 at [1] is below the minimum 0.0 N"),
        ("loads", ["a"], "expected numbers"),
        ("marked", [0.5], "expected true/false"),
        ("codes", [[1, 2.5]], "whole numbers"),
        ("codes", [[1, -1]], "below the minimum"),
    ],
)
def test_array_properties_are_validated_like_any_other(name, value, reason):
    survey = Survey("s")
    with pytest.raises(ValueError, match=r"^Survey 's'\." + name + ": .*" + reason.replace(
            "[", r"\[").replace("]", r"\]").replace("(", r"\(").replace(")", r"\)")):
        survey.set_property(name, value)
    assert survey.get_property(name) is None  # refused: nothing changed


def test_a_component_s_array_state_is_saved_edited_and_described_without_code_of_its_own(
        tmp_path):
    from zora.view import editor

    model = zora.Model()
    survey = model.add(Survey("s"))
    points = np.array([[0.1, 0.2, 0.3], [1.0 / 3.0, 2e-300, -7.5]])
    survey.points = points
    survey.loads = [3.0, 0.0]
    survey.marked = [True, False]
    survey.codes = [[1, 2], [3, 4]]
    seen = []
    survey.observe("loads", seen.append)
    survey.loads = [3.0, 0.0]  # the same values: no change event
    survey.loads = [3.0, 1.0]
    assert len(seen) == 1 and seen[0].new.tolist() == [3.0, 1.0]
    with pytest.raises(ValueError, match="read-only"):
        survey.points[0, 0] = 9.0  # what get gives cannot be written through
    zora.save(model, tmp_path / "s.xml")
    text = (tmp_path / "s.xml").read_text()
    assert '<array name="points" dtype="float64" shape="2 3">' in text
    back = zora.load(tmp_path / "s.xml").find("s")
    assert back.points.tobytes() == points.tobytes()  # bit for bit
    assert back.loads.tolist() == [3.0, 1.0] and back.marked.tolist() == [True, False]
    assert back.codes.dtype == np.int64 and back.codes.tolist() == [[1, 2], [3, 4]]
    rows = {row.name: row for row in editor.fields(back)}
    assert rows["points"].readonly and rows["points"].value == "2 x 3: -7.5 to 0.3333"
    assert rows["marked"].value == "2: 1 true"
    assert "points (array N x 3 float64, m): surveyed points" in Survey.__doc__
    unset = Survey("u")
    assert "points" not in {row.name for row in editor.fields(unset)}  # nothing to show


def test_a_file_array_the_class_does_not_have_or_does_not_fit_is_one_line(tmp_path):
    model = zora.Model()
    model.add(Survey("s")).set_property("loads", [1.0, 2.0])
    zora.save(model, tmp_path / "s.xml")
    text = (tmp_path / "s.xml").read_text()
    for bad, reason in ((text.replace('name="loads"', 'name="weights"'),
                         "test.Survey has no saved array property 'weights'"),
                        (text.replace(">1.0\n2.0<", ">1.0\n-2.0<"),
                         "Survey 'model/s'.loads: value -2.0 at [1] is below the minimum 0.0 N")):
        path = tmp_path / "bad.xml"
        path.write_text(bad)
        with pytest.raises(zora.io.FileFormatError) as info:
            zora.load(path)
        message = str(info.value)
        line = bad[: bad.index("<array")].count("\n") + 1  # the <array> element's line
        assert message.startswith(f"{path}:{line}:") and reason in message
        assert "\n" not in message
