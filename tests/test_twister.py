"""The Groningen Twister: habitats, rules, targets, exports and exact resume."""

from __future__ import annotations

import csv
import json

import ezdxf
import numpy as np
import pytest
import rhino3dm
from conftest import SMALL_HABITAT, settled_small_twister, small_habitat

import zora
from zora.apps.twister import twister
from zora.apps.twister.habitat import HabitatError, read, stadsbalkon
from zora.apps.twister.swarm import MENDS_AT_LEAST
from zora.cli import main

SMALL = SMALL_HABITAT


@pytest.fixture
def small(tmp_path):
    path = tmp_path / "small.json"
    path.write_text(json.dumps(SMALL))
    return path


def assert_targets(metrics, economy=1.5):
    assert metrics["violations"] == 0, metrics
    assert metrics["carried_share"] >= 0.98, metrics
    assert metrics["economy"] < economy, metrics


@pytest.mark.slow
def test_small_concave_habitat_settles_to_targets(settled, tmp_path):
    path, run = settled_small_twister(settled, tmp_path)  # settled once for every test
    m = zora.load(path)
    assert run["stable"]
    # a slab this small is mostly edge, where circles must overlap the outline
    assert_targets(m.metrics(), economy=1.8)


@pytest.mark.slow
@pytest.mark.parametrize("plan", ["builtin", "examples/habitats/courtyard.json"])
def test_shipped_habitats_settle_to_targets(plan):
    m = twister(habitat="" if plan == "builtin" else plan)
    result = m.run(until_stable=True, max_steps=20_000)
    metrics = m.metrics()
    assert result.stable
    # thinned out: at most the top of 64 runs' spread (32 seeds x 2 plans: 1.149-1.225x
    # since the pull is a force that goes on after the thinning, 51 of 64 at <= 1.2x;
    # 1.19-1.28x before, 1.22-1.40x before the tops moved to their cells' centres, 1.37x
    # without the thinning), and carried as required (all 64 runs >= 99.19 %)
    assert m.find("swarm").thinning == "done"
    assert_targets(metrics, economy=1.23)
    assert metrics["carried_share"] >= 0.99, metrics
    if plan == "builtin":
        assert 120 <= metrics["columns"] <= 180  # "roughly 150"


# an L-shaped slab with an opening and two paths across (benchmarks/quality.py's
# generated habitat-1-2): with seed 6 its forest of 66 columns came to rest at 98.8 %
# carried, every hole beside a column at the largest size, after the 3 mends that 5 % of
# the columns allowed; since a limit takes the speed against its whole move, seeds 4 and
# 7 need 4 mends (of 10 seeds, the most; none ends below 99.16 %)
L_HABITAT = {
    "slab": {"outline": [[0, 0], [63.59548596793951, 0], [63.59548596793951, 19.72806111354609],
                         [36.30385334680927, 19.72806111354609],
                         [36.30385334680927, 35.48096777227437], [0, 35.48096777227437]],
             "height": 5.838177239267645},
    "openings": [[[19.161089558086005, 10.470912841206058],
                  [25.718415078352358, 10.470912841206058],
                  [25.718415078352358, 17.02823836147241],
                  [19.161089558086005, 17.02823836147241]]],
    "joints": [],
    "paths": [{"centreline": [[56.64840874327466, -5], [13.067451436664692, 40.48096777227437]],
               "width": 2.9822123881993363},
              {"centreline": [[27.655718054604975, -5], [36.594649496497006, 40.48096777227437]],
               "width": 2.5244906774933633}]}


@pytest.mark.slow
def test_a_small_forest_thinned_too_far_is_mended_until_carried(tmp_path):
    path = tmp_path / "l.json"
    path.write_text(json.dumps(L_HABITAT))
    m = twister(habitat=str(path), seed=4)
    assert m.run(until_stable=True, max_steps=20_000).stable
    metrics = m.metrics()
    assert metrics["carried_share"] >= 0.99, metrics
    assert metrics["violations"] == 0
    assert m.find("swarm").mends > 3  # more than 5 % of its columns


@pytest.mark.slow
def test_a_forest_that_cannot_be_mended_goes_back_to_the_last_one_that_carried(tmp_path):
    # the L-shaped habitat with seed 4 needs 4 mends; with three allowed (mend_share 0:
    # MENDS_AT_LEAST) it stays short, and goes back to the forest the thinning last took
    # columns from
    path = tmp_path / "l.json"
    path.write_text(json.dumps(L_HABITAT))
    m = twister(habitat=str(path), seed=4)
    swarm = m.find("swarm")
    swarm.mend_share = 0.0
    seen: dict = {"restored": []}

    def watch(model):
        forest = swarm.carried_forest
        if len(forest):
            seen["forest"] = forest.copy()
        elif "forest" in seen:  # used this step: the forest is back as it was
            c = seen.pop("forest")
            want = np.hstack([c[:, 1:3], c[:, 7:9], c[:, 13:14]])
            seen["restored"].append(np.array_equal(_forest(model),
                                                   want[np.lexsort(want.T[::-1])])
                                    and _sized(model))

    m.on_step(watch)
    assert m.run(until_stable=True, max_steps=20_000).stable
    metrics = m.metrics()
    assert swarm.mends == MENDS_AT_LEAST and swarm.thinning == "done"
    assert seen["restored"] == [True]
    assert metrics["carried_share"] >= 0.99 and metrics["violations"] == 0, metrics


def test_resume_is_exact_through_splits_and_deaths(small, tmp_path):
    def build():
        return twister(habitat=str(small), seed=5)

    straight = build()
    straight.run(steps=300)
    first = build()
    first.run(steps=150)
    zora.save(first, tmp_path / "s.xml")
    resumed = zora.load(tmp_path / "s.xml")
    resumed.run(steps=150)
    assert resumed.find("swarm").last_event > 0  # agents did split or die on the way
    for key in ("pos", "vel"):
        assert np.array_equal(straight.world.bodies.col(key), resumed.world.bodies.col(key))
    assert [c.diameter for c in straight.find("columns")] == \
        [c.diameter for c in resumed.find("columns")]


def test_fixed_column_stays_and_keeps_its_size(small):
    m = twister(habitat=str(small), seed=1)
    column = m.find("columns")[0]
    column.fixed = True
    where, size = column.top.position.copy(), column.diameter
    m.run(steps=400)
    assert not column.removed
    assert np.array_equal(column.top.position, where) and column.diameter == size


def test_exports(small, tmp_path, capsys):
    state = tmp_path / "columns.xml"
    assert main(["run", "twister", "--habitat", str(small), "--steps", "200", "--out",
                 str(state), "--quiet"]) == 0
    for fmt in ("csv", "dxf", "3dm", "vrml"):
        assert main(["export", str(state), "--to", fmt, "-o", str(tmp_path / f"c.{fmt}")]) == 0
    capsys.readouterr()
    model = zora.load(state)
    n = len(model.find("columns"))
    rows = list(csv.DictReader((tmp_path / "c.csv").open()))
    assert list(rows[0]) == ["id", "top_x", "top_y", "top_z", "foot_x", "foot_y", "foot_z",
                             "diameter", "tilt_deg", "bearing_radius"]
    assert len(rows) == n
    assert all(float(r["tilt_deg"]) <= 10 + 1e-9 for r in rows)
    doc = ezdxf.readfile(tmp_path / "c.dxf")
    assert len(doc.modelspace().query("LINE[layer=='COLUMN_AXES']")) == n
    assert len(doc.modelspace().query("CIRCLE[layer=='BEARING']")) == n
    f = rhino3dm.File3dm.Read(str(tmp_path / "c.3dm"))
    assert {"COLUMN_AXES", "BEARING", "SLAB"} <= {layer.Name for layer in f.Layers}
    assert (tmp_path / "c.vrml").read_text().count("Cylinder") == n
    assert main(["info", str(state), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["columns"] == n


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(colour="red"), "unknown key 'colour'"),
        (lambda d: d.pop("slab"), "'slab' is required"),
        (lambda d: d["slab"].update(height="tall"), "expected a number"),
        (lambda d: d["slab"].update(outline=[[0, 0], [1, 1]]), "at least 3"),
        (lambda d: d.update(openings=[[[1, 1], [5, 1], [5, 5], [1, 5]],
                                      [[3, 3], [7, 3], [7, 7], [3, 7]]]), "overlaps"),
        (lambda d: d.update(openings=[[[40, 1], [45, 1], [45, 5]]]), "inside the slab"),
        (lambda d: d.update(paths=[{"centreline": [[0, 0], [1, 1]], "width": -1}]),
         "outside"),
        (lambda d: d.update(columns={"max_diameter": 0.1}), "min_diameter exceeds"),
        (lambda d: d.update(joints=[[[10, 10], [10, 10]]]), "the line has no length"),
        (lambda d: d.update(paths=[{"centreline": [[3, 4], [3, 4], [3, 4]], "width": 2}]),
         "centreline: the line has no length"),
    ],
)
def test_bad_habitats_are_rejected_in_one_line(tmp_path, capsys, change, message):
    data = json.loads(json.dumps(SMALL))
    change(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(HabitatError, match=message):
        read(path)
    assert main(["run", "twister", "--habitat", str(path), "--steps", "1"]) == 2
    err = capsys.readouterr().err
    assert message in err and str(path) in err and err.count("\n") == 1


def test_dxf_habitat(tmp_path):
    doc = ezdxf.new()
    msp = doc.modelspace()
    plan = stadsbalkon()
    msp.add_lwpolyline(plan.outline.tolist(), close=True, dxfattribs={"layer": "SLAB"})
    for o in plan.openings:
        msp.add_lwpolyline(o.tolist(), close=True, dxfattribs={"layer": "OPENING"})
    for j in plan.joints:
        msp.add_line(*[tuple(p) for p in j.tolist()], dxfattribs={"layer": "JOINT"})
    for p in plan.paths:
        msp.add_lwpolyline(p.centreline.tolist(), dxfattribs={"layer": "PATH"})
    path = tmp_path / "plan.dxf"
    doc.saveas(path)
    read_back = read(path, path_width=3.5)
    assert np.array_equal(read_back.outline, plan.outline)
    assert len(read_back.openings) == 3 and len(read_back.joints) == 2
    assert [p.width for p in read_back.paths] == [3.5, 3.5, 3.5]


def test_a_top_moves_to_the_centre_of_its_cell(tmp_path):
    """Lloyd's step: a lone column's cell is the whole square slab, so its top is drawn
    towards the square's centre; without the pull nothing moves it (no edge is near)."""
    path = tmp_path / "square.json"
    path.write_text(json.dumps({"slab": {"outline": [[0, 0], [12, 0], [12, 12], [0, 12]],
                                         "height": 4.0}}))
    travelled = {}
    for pull in (4.0, 0.0):
        m = twister(habitat=str(path), start_fraction=0.01)
        swarm = m.find("swarm")
        swarm.cell_pull = pull
        column = m.find("columns")[0]
        rows = m.world.bodies.rows([column.top.id, column.foot.id])
        m.world.bodies.col("pos")[rows, :2] = (4.0, 5.0)  # upright, off the centre
        start = np.hypot(*(np.asarray(column.top.position[:2]) - 6.0))
        m.run(steps=80)  # 4 s: one column, which only grows in this time
        assert len(m.find("columns")) == 1
        np.testing.assert_allclose(column.cell_centre[:2], (6.0, 6.0), atol=0.2)
        travelled[pull] = start - np.hypot(*(np.asarray(column.top.position[:2]) - 6.0))
    assert travelled[4.0] > 0.3, travelled  # of 2.24 m, the foot dragged along
    assert abs(travelled[0.0]) < 1e-6, travelled


def test_a_state_saved_before_the_cells_resumes_undisturbed(small, tmp_path):
    """A file without cell centres (saved before they existed) loads with their default,
    the origin: no top is pulled there before the columns have measured their cells."""
    import re

    m = twister(habitat=str(small), seed=5)
    m.run(steps=30)  # past a measurement: the cells are known
    zora.save(m, tmp_path / "new.xml")
    old = re.sub(r' cell_centre="[^"]*"| cells_sensed="[^"]*"', "",
                 (tmp_path / "new.xml").read_text())
    assert "cell_centre" not in old
    (tmp_path / "old.xml").write_text(old)
    resumed = zora.load(tmp_path / "old.xml")
    assert all(tuple(c.cell_centre) == (0.0, 0.0, 0.0) for c in resumed.find("columns"))

    def tops(model):
        return {c.uid: np.asarray(c.top.position) for c in model.find("columns")}

    m.run(steps=5)
    resumed.run(steps=5)  # no measurement in these 0.25 s
    after, straight = tops(resumed), tops(m)
    assert after.keys() == straight.keys()
    # without the pull the new file has, the old file's tops go where the crowd alone
    # takes them: a little off the straight run
    off = max(np.hypot(*(top - straight[uid])[:2]) for uid, top in after.items())
    assert off < 0.5, off  # 0.17 m; pulled to the origin, they went 3.6 m astray


def test_a_column_on_a_path_is_moved_clear_and_every_rule_holds_each_step(tmp_path):
    """The pushes are soft; the rules are hard limits. A column planted with its top and
    foot on a path's centreline, its foot pressed back towards the path by a pull, ends
    with the foot clear of the path, leaning no more than the tilt limit, at every step."""
    path = tmp_path / "crossed.json"
    path.write_text(json.dumps({
        "slab": {"outline": [[0, 0], [16, 0], [16, 16], [0, 16]], "height": 4.0},
        "paths": [{"centreline": [[-1, 8], [17, 8]], "width": 3.0}]}))
    m = twister(habitat=str(path), start_fraction=0.01)
    swarm = m.find("swarm")
    column = m.find("columns")[0]
    rows = m.world.bodies.rows([column.top.id, column.foot.id])
    m.world.bodies.col("pos")[rows, :2] = (8.0, 8.0)
    m.add(zora.Gravity(swarm.feet, acceleration=(0.0, -2.0, 0.0), name="press"))
    for _ in range(200):
        m.step()
        metrics = m.metrics()
        assert metrics["path_violations"] == 0 and metrics["tilt_violations"] == 0, metrics
    foot = np.asarray(column.foot.position)
    assert abs(foot[1] - 8.0) >= 1.5 + column.diameter / 2


def _forest(model):
    """(top x, y, foot x, y, diameter) of every column, sorted: the forest as it stands."""
    swarm = model.find("swarm")
    cols, top_rows, foot_rows = swarm.column_list()
    pos = model.world.bodies.col("pos")
    rows = np.hstack([pos[top_rows, :2], pos[foot_rows, :2],
                      np.array([[c.diameter] for c in cols])])
    return rows[np.lexsort(rows.T[::-1])]


def _sized(model) -> bool:
    """Whether every column's top has its bearing radius and its foot half its diameter,
    as the next step's pushes and clearances need."""
    swarm = model.find("swarm")
    cols, top_rows, foot_rows = swarm.column_list()
    d = np.array([c.diameter for c in cols])
    radius = model.world.bodies.col("radius")
    return (np.array_equal(radius[top_rows], swarm.bearing_radius_per_diameter * d)
            and np.array_equal(radius[foot_rows], d / 2))


def _untried_twister(settled, folder) -> str:
    """The small Twister habitat settled without trials (``thin_trials`` 0), saved once
    per test run; set ``thin_trials`` on the loaded model to start them."""
    from zora.apps.twister import twister

    def build() -> zora.Model:
        model = twister(habitat=str(small_habitat(folder)), seed=2)
        model.find("swarm").thin_trials = 0
        return model

    return settled("small-twister-untried", build, until_stable=True, max_steps=20_000)[0]


@pytest.mark.slow
def test_trials_take_columns_out_and_put_a_failed_one_back_exactly(settled, tmp_path):
    model = zora.load(_untried_twister(settled, tmp_path))
    before = model.metrics()
    swarm = model.find("swarm")
    swarm.thin_trials = 2
    seen = {"failures": 0, "restored": []}

    def watch(m):
        checkpoint = swarm.checkpoint
        if len(checkpoint):
            seen["checkpoint"] = checkpoint.copy()
        # a success does not wipe out the failures: the trials end after thin_trials
        # failures in all (a success and a failure in turn went on for ever)
        assert swarm.trials_failed >= seen["failures"]
        if swarm.trials_failed > seen["failures"]:  # a failure was put back this step
            c = seen["checkpoint"]
            want = np.hstack([c[:, 1:3], c[:, 7:9], c[:, 13:14]])
            seen["restored"].append(np.array_equal(_forest(m),
                                                   want[np.lexsort(want.T[::-1])])
                                    and _sized(m))
        seen["failures"] = swarm.trials_failed

    model.on_step(watch)
    result = model.run(until_stable=True, max_steps=40_000)
    after = model.metrics()
    assert result.stable
    assert swarm.trials_failed == 2 and swarm.trial_started < 0  # the trials are over
    assert seen["restored"] and all(seen["restored"])  # every failure put back to the bit
    assert after["columns"] <= before["columns"]
    assert after["violations"] == 0 and after["carried_share"] >= 0.99, after
    assert sum(c.tried for c in model.find("columns")) >= 1  # a put-back column is marked


@pytest.mark.slow
def test_a_state_saved_during_a_trial_resumes_exactly(settled, tmp_path):
    model = zora.load(_untried_twister(settled, tmp_path))
    swarm = model.find("swarm")
    swarm.thin_trials = 3
    for _ in range(20_000):
        model.step()
        if swarm.trial_started >= 0:
            break
    assert swarm.trial_started >= 0 and len(swarm.checkpoint)
    zora.save(model, tmp_path / "trial.xml")
    resumed = zora.load(tmp_path / "trial.xml")
    assert np.array_equal(resumed.find("swarm").checkpoint, swarm.checkpoint)
    model.run(steps=400)
    resumed.run(steps=400)
    for key in ("pos", "vel"):
        assert np.array_equal(model.world.bodies.col(key), resumed.world.bodies.col(key))
    assert resumed.find("swarm").trials_failed == swarm.trials_failed


@pytest.mark.slow
def test_a_column_that_wants_to_split_after_a_trial_sends_the_forest_back(settled, tmp_path):
    """After a trial that succeeded, its checkpoint stands and no column splits; one that
    wants to (at the largest size, its cell bare) waits, and the forest goes back to the
    checkpoint. (It used to wait unseen for ever: the run never settled.)"""
    model = zora.load(_untried_twister(settled, tmp_path))
    swarm = model.find("swarm")
    swarm.thin_trials = 3
    swarm.thin_carried = 0.5  # a hole never makes the slab short: only the wait can act
    cols, top_rows, foot_rows = swarm.column_list()
    swarm.set_property("checkpoint", swarm._checkpoint(cols, top_rows, foot_rows))
    # a hole no neighbour can close: a column and its nearest neighbour gone
    tops = model.world.bodies.col("pos")[top_rows, :2]
    near = np.argsort(np.linalg.norm(tops - tops[0], axis=1))[:2]
    for k in near.tolist():
        swarm.remove_column(cols[k])
    want = len(cols)
    for _ in range(4000):  # 200 s at most
        model.step()
        if swarm.trials_failed:
            break
    assert swarm.trials_failed == 1 and len(swarm.column_list()[0]) == want
    assert len(swarm.checkpoint) == 0


@pytest.mark.slow
def test_a_stuck_top_is_drawn_to_its_bare_slab_only_while_a_mend_is_left(settled, tmp_path):
    # short of cover, a column at the largest size with bare slab in its cell is drawn
    # towards that slab; once the mends are used up, to its cell's centre like the others
    # (moves towards bare slab then only open other holes: the forest never came to rest)
    model = zora.load(settled_small_twister(settled, tmp_path)[0])
    swarm = model.find("swarm")
    cols, _, _ = swarm.column_list()
    col = cols[0]
    col.set_property("diameter", swarm.max_diameter)
    col.set_property("uncovered", 5.0)
    col.set_property("hole", (3.0, 4.0, 0.0))
    swarm.set_property("carried", swarm.thin_carried - 0.01)  # short of cover
    swarm.set_property("mends", 0)
    assert swarm.thinning != "waiting" and not any(c.fixed for c in cols)
    _, goals, _ = swarm.pull_goals()
    assert goals[0] == pytest.approx([3.0, 4.0])
    swarm.set_property("mends", len(cols))  # no mend left
    _, goals, _ = swarm.pull_goals()
    assert goals[0] == pytest.approx(col.cell_centre[:2])
    assert not np.allclose(goals[0], [3.0, 4.0])
