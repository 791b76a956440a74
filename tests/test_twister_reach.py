"""Where the Twister's columns can stand and how much of the slab they can carry, known
before a run: a habitat with no room for a column is refused in one line, one whose slab
cannot be carried to the aim says how much can, and the swarm settles on it instead of
splitting and dying for ever beside slab no column may reach."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from zora.apps.twister import reach, twister
from zora.apps.twister.habitat import CARRIED_AIM, HabitatError, from_dict, read, stadsbalkon
from zora.apps.twister.metrics import measure
from zora.cli import EXIT_USAGE, main

SQUARE = [[0, 0], [30, 0], [30, 30], [0, 30]]


def habitat(paths=(), outline=SQUARE, **extra):
    return {"slab": {"outline": outline, "height": 5.0},
            "paths": [{"centreline": c, "width": w} for c, w in paths], **extra}


def test_the_shipped_habitats_can_be_carried_whole():
    for plan in (stadsbalkon(), read("examples/habitats/courtyard.json")):
        room = reach.reach(plan)
        assert room.carried_max == pytest.approx(1.0, abs=1e-9)
        assert not plan.notes


def test_the_share_beside_a_wide_path_matches_the_strip_no_bearing_circle_reaches():
    # a straight path 14 m wide across the middle of a 30 m square: a foot stays
    # 7 + d/2 off its centreline, a top at most the lean h tan(10 deg) from its foot, and
    # its bearing circle reaches 6 d: the strip within 7 - lean - 5.5 d (d at its
    # largest, 0.6 m) of the centreline is out of reach on both sides
    plan = from_dict(habitat([([[15, -5], [15, 35]], 14.0)]))
    lean = 5.0 * math.tan(math.radians(10.0))
    exact = 1.0 - 2 * (7.0 - lean - 5.5 * 0.6) / 30.0
    room = reach.reach(plan)
    assert exact <= room.carried_max <= exact + 0.004  # an upper bound, tight
    assert room.uncovered_at is not None and abs(room.uncovered_at[0] - 15) < 2.9
    assert len(plan.notes) == 1 and f"at most {100 * room.carried_max:.1f} %" in plan.notes[0]
    assert f"{100 * CARRIED_AIM:g} %" in plan.notes[0]


@pytest.mark.parametrize("data, why", [
    (habitat(outline=[[0, 0], [20, 0], [20, 0.2], [0, 0.2]]), "nowhere wider than a column"),
    (habitat([([[15, -5], [15, 35]], 50.0)]), "the paths take the ground"),
    (habitat(openings=[[[0.1, 0.1], [29.9, 0.1], [29.9, 29.9], [0.1, 29.9]]]),
     "openings and joints leave no room"),
])
def test_a_habitat_with_no_room_for_a_column_is_refused(tmp_path, capsys, data, why):
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps(data))
    out = tmp_path / "state.xml"
    out.write_text("kept")
    code = main(["run", "twister", "--habitat", str(plan), "--steps", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE
    assert err.count("\n") == 1 and "Traceback" not in err
    assert str(plan) in err and "no column can stand" in err and why in err
    assert out.read_text() == "kept"
    with pytest.raises(HabitatError, match="no column can stand"):
        from_dict(data, str(plan))


def test_a_slab_that_fits_only_the_smallest_columns_is_not_refused():
    # 0.3 m wide: a 0.25 m column stands with its edge clearance, a 0.6 m one would not
    plan = from_dict(habitat(outline=[[0, 0], [4, 0], [4, 0.3], [0, 0.3]]))
    assert reach.top_region(plan, 0.25).area > 0
    assert reach.top_region(plan, 0.6).is_empty


def test_the_swarm_settles_on_both_sides_of_a_path_wider_than_its_reach(tmp_path, capsys):
    # 12 m of slab on each side of a 14 m path: the slab over the path is no column's
    # load, and the side without a column at the start gets one from a split beside it
    data = habitat([([[17, -5], [17, 17]], 14.0)], outline=[[0, 0], [34, 0], [34, 12],
                                                             [0, 12]])
    plan = tmp_path / "wide-path.json"
    plan.write_text(json.dumps(data))
    model = twister(str(plan), seed=4, start_fraction=0.2)  # none on the left
    model.run(max_steps=60_000, until_stable=True)
    assert model.find("swarm").settled()
    m = measure(model)
    assert m["violations"] == 0
    room = reach.reach(model.find("habitat").plan())
    assert 0.85 * room.carried_max <= m["carried_share"] <= room.carried_max
    tops = model.world.bodies.col("pos")[model.find("swarm").column_list()[1], 0]
    assert (tops < 17).any() and (tops > 17).any()
    # the note goes to the user before the run
    assert main(["run", "twister", "--habitat", str(plan), "--steps", "1"]) == 0
    assert "at most" in capsys.readouterr().err


def test_a_split_beyond_a_wide_path_goes_where_its_hole_is():
    plan = from_dict(habitat([([[15, -5], [15, 35]], 14.0)]))
    model = twister("", seed=0)
    swarm = model.find("swarm")
    model.find("habitat").spec = plan.to_json()
    step = 3.0
    landing = swarm._standing_near(np.array([11.0, 10.0]), np.array([25.0, 10.0]), step)
    assert landing is not None and landing[0] > 21 and abs(landing[1] - 10) < 1e-6
    # a point where a top may stand, or a hole the limits leave it near enough to, stays
    assert swarm._standing_near(np.array([5.0, 10.0]), np.array([25.0, 10.0]), step) is None
    assert swarm._standing_near(np.array([11.0, 10.0]), np.array([7.0, 10.0]), step) is None


def test_the_room_caps_a_column_where_the_slab_is_narrow_and_nowhere_else():
    narrow = from_dict(habitat(outline=[[0, 0], [20, 0], [20, 0.5], [0, 0.5]]))
    grid = reach.room_grid(narrow)
    cap = grid.at(np.array([[10.0, 0.25], [3.0, 0.2]]))
    # half a metre wide: a column of at most 0.5 m, the grid erring by two cells at most
    assert (cap <= 0.5 + 1e-9).all() and (cap >= 0.5 - 2 * reach.ROOM_SPACING).all()
    # a wedge between the slab's edge y = 0 and a 3 m path rising from it at 20 degrees:
    # a top in its tip has room for less than the largest column, one further out for it
    rise = math.tan(math.radians(20))
    wedge = from_dict(habitat([([[-1, 1 - rise], [31, 1 + 31 * rise]], 3.0)]))
    grid = reach.room_grid(wedge)
    assert grid is not None
    tip, out = grid.at(np.array([[0.3, 0.15], [10.0, 1.0]]))
    assert 0.25 <= tip < 0.5 and out == pytest.approx(0.6)
    # the shipped courtyard and a plain square: nothing to cap
    assert reach.room_grid(from_dict(habitat())) is None
    assert reach.room_grid(read("examples/habitats/courtyard.json")) is None


def test_a_narrow_slab_settles_with_every_rule_kept(tmp_path):
    # 0.5 m wide: columns grew to the largest 0.6 m and broke the edge rule (3 of 3)
    plan = tmp_path / "narrow.json"
    plan.write_text(json.dumps(habitat(outline=[[0, 0], [20, 0], [20, 0.5], [0, 0.5]])))
    model = twister(str(plan), seed=0)
    model.run(max_steps=60_000, until_stable=True)
    m = measure(model)
    assert model.find("swarm").settled() and m["violations"] == 0
    assert max(c.diameter for c in model.find("swarm").column_list()[0]) <= 0.5



def test_the_room_follows_the_swarms_own_limits(tmp_path):
    # 0.8 m wide: room for 0.8 m, so a swarm allowed 1 m columns (--set swarm.max_diameter)
    # may grow past the habitat's 0.6 m there, up to what fits
    plan = tmp_path / "strip.json"
    plan.write_text(json.dumps(habitat(outline=[[0, 0], [20, 0], [20, 0.8], [0, 0.8]])))
    model = twister(str(plan), seed=0)
    swarm = model.find("swarm")
    middle = np.array([[10.0, 0.4]])
    assert swarm._room(middle, 0.25, 0.6) is None  # the habitat's 0.6 m fit: no cap
    swarm.max_diameter = 1.0
    cap = swarm._room(middle, 0.25, 1.0)[0]
    assert 0.8 - 2 * reach.ROOM_SPACING <= cap <= 0.8


@pytest.mark.parametrize("seed", [0, 1])
def test_a_small_forest_settles_with_the_slab_carried(tmp_path, seed):
    # 20 x 10 m, nine or ten columns: with the one mend 10 % of them allowed, seeds 0 and
    # 1 came to rest at 98.7 % and 98.2 %; at the 99 % line a shrink that opened the slab
    # only it carried made such a forest shrink and grow by turns for ever
    plan = tmp_path / "small.json"
    plan.write_text(json.dumps(habitat(outline=[[0, 0], [20, 0], [20, 10], [0, 10]])))
    model = twister(str(plan), seed=seed)
    assert model.run(until_stable=True, max_steps=40_000).stable
    m = measure(model)
    assert m["carried_share"] >= 0.99 and m["violations"] == 0, m


def test_zora_validate_reads_a_habitat_or_a_scene_as_a_run_would(tmp_path, capsys):
    wide = tmp_path / "wide.json"
    wide.write_text(json.dumps(habitat([([[15, -5], [15, 35]], 14.0)])))
    assert main(["validate", str(wide)]) == 0
    out, err = capsys.readouterr()
    assert out == "ok (habitat)\n" and "zora validate: note:" in err and "at most" in err
    none = tmp_path / "none.json"
    none.write_text(json.dumps(habitat([([[15, -5], [15, 35]], 50.0)])))
    assert main(["validate", str(none)]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no column can stand" in err and str(none) in err
    assert main(["validate", "examples/scenes/lantern.json"]) == 0
    assert capsys.readouterr().out == "ok (scene)\n"
    bad = tmp_path / "bad.json"
    bad.write_text('{"radius": -1}')
    assert main(["validate", str(bad)]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(bad) in err
