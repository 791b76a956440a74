"""The GUI's model side, without a browser: the generated editor, the session, renderers,
picking and dragging through the viewer's own handlers."""

from __future__ import annotations

import contextlib
import subprocess
import sys
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import shapely

import zora
from zora.apps.catalog import build_model
from zora.io import load, save
from zora.physics.world import HELD
from zora.view import editor
from zora.view.session import Session


class Louvre(zora.Component, type_name="tests.Louvre"):
    """A user's component class: the editor must offer exactly these properties."""

    angle = zora.Property("float", 15.0, unit="deg", min=-80.0, max=80.0, doc="blade angle")
    blades = zora.Property("int", 12, min=1, max=200, doc="number of blades")
    open = zora.Property("bool", True, doc="whether it is open")
    finish = zora.Property("choice", "oak", choices=("oak", "larch", "steel"))
    axis = zora.Property("vec3", (0.0, 0.0, 1.0), unit="m", min=-1.0, max=1.0)
    note = zora.Property("str", "", doc="free text")
    load = zora.Property("float", 0.0, unit="N", readonly=True, saved=False)
    stiffness = zora.Property("float", 2e5, unit="N/m", min=0.0, doc="open above")
    span = zora.Property("float", 0.4, unit="m", min=0.01, max=100.0, doc="four decades")


@contextlib.contextmanager
def viewing(model: zora.Model) -> Iterator[tuple[Session, Any]]:
    """A paused session of ``model`` with a viewer on any free port, closed afterwards."""
    from zora.view.viewer import Viewer

    session = Session(model, paused=True)
    viewer = Viewer(session, port=0)
    try:
        yield session, viewer
    finally:
        viewer.close()


def net(rows: int = 6) -> zora.Model:
    m = zora.Model(dt=5e-3, seed=3)
    ii, jj = np.meshgrid(np.arange(rows), np.arange(rows), indexing="ij")
    P = np.stack([jj.ravel() * 0.5, ii.ravel() * 0.5, np.zeros(rows * rows)], axis=1)
    g = m.add(zora.ParticleGroup("net", positions=P))
    g[0].fixed = True
    g[rows - 1].fixed = True
    idx = np.arange(rows * rows).reshape(rows, rows)
    E = np.concatenate([np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], 1),
                        np.stack([idx[:-1].ravel(), idx[1:].ravel()], 1)])
    m.add(zora.SpringGroup("edges", g, pairs=E, stiffness=80.0, damping=0.5,
                           rest_length=0.5))
    m.add(zora.Gravity(g, acceleration=(0, 0, -9.81)))
    return m


def test_editor_offers_exactly_the_properties_of_a_user_class():
    louvre = Louvre(name="louvre")
    rows = {f.name: f for f in editor.fields(louvre)}
    assert list(rows) == ["name", "angle", "blades", "open", "finish", "axis", "note", "load",
                          "stiffness", "span"]
    # a range a slider covers: a slider, stepping at three digits of the value
    assert rows["angle"].widget == "slider"
    assert (rows["angle"].min, rows["angle"].max, rows["angle"].unit) == (-80.0, 80.0, "deg")
    assert rows["angle"].label == "angle [deg]" and rows["angle"].doc == "blade angle"
    assert rows["angle"].step == pytest.approx(0.1)
    assert rows["blades"].widget == "slider" and rows["blades"].step == 1
    assert (rows["blades"].min, rows["blades"].max) == (1, 200)
    assert rows["open"].widget == "checkbox" and rows["open"].value is True
    assert rows["finish"].widget == "dropdown"
    assert rows["finish"].choices == ("oak", "larch", "steel")
    assert rows["axis"].widget == "vector3" and rows["axis"].value == (0.0, 0.0, 1.0)
    assert rows["load"].readonly and not rows["angle"].readonly
    # no upper bound, or four decades: typed, read exactly, exponents kept
    assert rows["stiffness"].widget == "number" and rows["stiffness"].value == "200000"
    assert rows["span"].widget == "number" and rows["span"].value == "0.4"
    stiffness = louvre.property_meta("stiffness")
    assert editor.parse(stiffness, "1e9") == 1e9
    assert editor.parse(stiffness, " 2.5e-4 ") == 2.5e-4
    with pytest.raises(ValueError, match="'1e' is not a number"):
        editor.parse(stiffness, "1e")
    with pytest.raises(ValueError, match="not a whole number"):
        editor.parse(louvre.property_meta("blades"), "2.5")
    assert editor.display(stiffness, 1e9, "number") == "1000000000"
    assert editor.display(stiffness, 2.5e-14, "number") == "2.5e-14"


def test_a_slider_steps_at_three_digits_of_the_value_and_gives_way_to_typing():
    angle = Louvre.angle
    assert editor.slider_step(angle, 15.0) == pytest.approx(0.1)
    assert editor.slider_step(angle, 2.5) == pytest.approx(0.01)  # finer for a small value
    assert editor.slider_step(angle, 0.25) is None  # 160,000 positions: typed
    assert editor.slider_step(angle, 95.0) is None  # outside its range: typed, then refused
    assert editor.slider_step(Louvre.span, 0.4) is None  # four decades
    assert editor.slider_step(Louvre.stiffness, 1.0) is None  # no upper bound


def test_an_edit_reaches_the_model_through_the_same_validation():
    m = zora.Model()
    louvre = m.add(Louvre(name="louvre"))
    session = Session(m, paused=True)
    assert session.edit(louvre, "angle", 30.0) is None
    assert louvre.angle == 30.0
    error = session.edit(louvre, "angle", 95.0)
    assert error == "Louvre 'model/louvre'.angle: 95.0 is above the maximum 80.0 deg"
    assert louvre.angle == 30.0  # a refused value changes nothing
    assert session.edit(louvre, "finish", "teak").startswith("Louvre 'model/louvre'.finish:")
    assert session.edit(louvre, "load", 3.0) == \
        "Louvre 'model/louvre': property 'load' is read-only"
    axis = editor.parse(louvre.property_meta("axis"), (0.0, 0.6, 0.8))
    assert session.edit(louvre, "axis", axis) is None
    np.testing.assert_array_equal(louvre.axis, [0.0, 0.6, 0.8])


def test_viewing_does_not_change_what_the_simulation_computes():
    """Frames are read while the session steps; the result is bit for bit a headless run."""
    from zora.view.viewer import Viewer

    viewed = net()
    session = Session(viewed, paused=True, steps_per_frame=7)
    viewer = Viewer(session, port=0, fps=200)
    try:
        session.start()
        session.play()
        end = time.monotonic() + 120  # a generous limit for a busy machine
        while session.steps_taken < 300 or viewer.frames <= 3:  # frames read mid-run
            assert time.monotonic() < end, "the session did not step or draw"
            time.sleep(0.01)
        session.pause()
        session.step(50)  # single steps after a paused batch, as the Step button does
    finally:
        session.close()
        viewer.close()
    assert viewed.step_count == session.steps_taken >= 350
    headless = net()
    headless.run(viewed.step_count)
    np.testing.assert_array_equal(viewed.find("net").positions,
                                  headless.find("net").positions)


def test_states_look_the_same_within_the_tolerance_and_by_kind():
    from zora.view.stillness import looks_the_same

    a = (np.zeros((3, 3)), np.arange(3), {"d": np.ones(2)}, [zora.Particle()], 0.5)
    near = (np.full((3, 3), 1e-3), np.arange(3), {"d": np.ones(2)}, a[3], 0.5)
    assert looks_the_same(a, near, 1e-3) and not looks_the_same(a, near, 9e-4)
    assert not looks_the_same(a, (a[0], np.arange(3) + 1, *a[2:]), 1.0)  # ints exactly
    assert not looks_the_same(a, (a[0], a[1], {"e": np.ones(2)}, *a[3:]), 1.0)
    assert not looks_the_same(a, (*a[:3], [zora.Particle()], 0.5), 1.0)  # another body
    assert not looks_the_same(np.zeros(2), np.zeros(3), 1.0)
    assert not looks_the_same(np.zeros(2), np.zeros(2, dtype=np.float32), 1.0)
    assert not looks_the_same(np.array([np.nan]), np.array([np.nan]), 1.0)
    assert not looks_the_same(a, list(a), 1.0)


def test_a_still_model_sends_nothing_and_a_visible_move_is_sent():
    """Frames of a model that does not move send no change (a browser painting in
    software stays idle); movement below a hundredth of a mark adds up until it is sent."""
    from zora.view.viewer import STILL

    m = net()
    node = m.find("net")[7]

    def frames_after(viewer: Any, count: int) -> None:
        goal, end = viewer.frames + count, time.monotonic() + 120
        while viewer.frames < goal:
            assert time.monotonic() < end, "the viewer drew no frames"
            time.sleep(0.01)

    with viewing(m) as (session, viewer):
        frames_after(viewer, 3)
        sent = viewer.frames_changed
        frames_after(viewer, 5)
        assert viewer.frames_changed == sent  # nothing moved, nothing sent
        particles = viewer.renderers[0]
        step = np.array([viewer.size * STILL * 0.6, 0.0, 0.0])
        start = node.position.copy()
        with session.lock:
            node.position = start + step
        frames_after(viewer, 5)
        assert viewer.frames_changed == sent  # under the threshold
        np.testing.assert_allclose(particles.drawn_positions_of(node.body_ids()), [start])
        with session.lock:
            node.position = start + 2 * step  # 1.2 thresholds from what was sent
        frames_after(viewer, 5)
        assert viewer.frames_changed > sent
        np.testing.assert_allclose(particles.drawn_positions_of(node.body_ids()),
                                   [start + 2 * step])


def test_held_bodies_stay_at_the_pointer_and_move_again_after_release(tmp_path):
    m = net()
    session = Session(m, paused=True)
    group = m.find("net")
    i = 14
    target = np.array([1.0, 1.2, 0.7])
    session.hold([group[i].id], target)
    session.step(200)
    np.testing.assert_array_equal(group.positions[i], target)
    assert group.positions[i + 1, 2] < 0.7  # the rest of the net reacts around it
    save(m, tmp_path / "held.xml")
    session.release()
    assert session.held == []
    session.step(50)
    assert group.positions[i, 2] < target[2]  # it falls again
    again = load(tmp_path / "held.xml")
    assert not (again.world.bodies.col("flags") & HELD).any()  # holding is never saved


def test_reset_goes_back_to_the_first_state_exactly():
    m = net()
    first = m.find("net").positions.copy()
    session = Session(m, paused=True)
    session.step(100)
    session.reset()
    assert session.model is not m and session.model.step_count == 0
    np.testing.assert_array_equal(session.model.find("net").positions, first)
    session.step(100)
    m2 = net()
    m2.run(100)
    np.testing.assert_array_equal(session.model.find("net").positions,
                                  m2.find("net").positions)


class Runaway(zora.Relation, type_name="test.Runaway"):
    """A push of 1e308 N: no stiffness to refuse the step for, and in two steps the
    velocity is not finite."""

    per_instance = True

    def add_forces(self, world, state):
        state.force[:, 0] += 1e308


def test_divergence_pauses_with_the_message():
    m = zora.Model(dt=1.0)
    m.add(zora.Particle(position=(2, 0, 0)))
    m.add(Runaway("runaway"))
    session = Session(m, paused=True)
    assert not session.step(200)
    assert not session.playing
    assert session.error.startswith("step ") and "non-finite" in session.error


def test_metrics_history_keeps_application_figures():
    _, m = build_model("quadmesher")
    session = Session(m, paused=True)
    session.step(5)
    assert {"kinetic_energy_J", "faces", "irregular_nodes", "time_s"} <= set(
        session.history.columns)
    assert len(session.history.series("faces")) == len(session.history.series("time_s"))


def renderers_of(model):
    from zora.view import renderers

    class Scene:  # stands in for viser's scene API: records what is added
        def __getattr__(self, name):
            return lambda *a, **k: None

    return renderers.build(model, Scene(), renderers.mark_size(model))


def test_default_renderers_cover_the_toolbox_classes():
    from zora.view import renderers as r

    m = net()
    m.add(zora.Block(position=(0, 0, 2), size=(0.5, 0.5, 0.5)))
    m.add(zora.Plane(position=(0, 0, -3), size=(5, 5, 0), fixed=True))
    loose = m.add(zora.Group("loose"))
    p = loose.add(zora.Particle(position=(3, 3, 3)))
    q = loose.add(zora.Particle(position=(4, 3, 3)))
    loose.add(zora.Spring(p, q, stiffness=1.0))
    kinds = [type(x).__name__ for x in renderers_of(m)]
    assert kinds == ["ParticlesRenderer", "SpringsRenderer", "RigidBodyRenderer",
                     "RigidBodyRenderer", "MemberBodiesRenderer", "MemberRelationsRenderer"]
    rs = renderers_of(m)
    particles = rs[0]
    assert particles.pick(7) is not None and particles.pick(7).path == m.find("net")[7].path
    ids, pos, _flags = particles.read()
    np.testing.assert_array_equal(pos, m.find("net").positions)
    particles._ids = ids
    assert particles.drag_bodies(7).tolist() == [m.find("net")[7].id]
    springs = rs[1].segments()
    edges = m.find("edges")
    assert springs.shape == (len(edges), 2, 3)
    np.testing.assert_array_equal(springs[:, 0], m.find("net").positions[edges.pairs[:, 0]])
    assert rs[5].read().shape == (1, 2, 3)
    assert rs[4].pick(1).position.tolist() == [4.0, 3.0, 3.0]
    assert r.triangles([(0, 1, 2, 3)]).tolist() == [[0, 1, 2], [0, 2, 3]]


def test_applications_draw_with_their_own_renderers():
    _, twister = build_model("twister")
    kinds = [type(x).__name__ for x in renderers_of(twister)]
    assert kinds[:2] == ["HabitatRenderer", "SwarmRenderer"]
    # each path on the ground as the outline of its width (it was its centreline only)
    ground = renderers_of(twister)[0].segments()
    ground = ground[ground[:, 0, 2] == 0.0].reshape(-1, 3)[:, :2]
    plan = twister.find("habitat").plan()
    off = [shapely.distance(shapely.LineString(p.centreline), shapely.points(ground))
           for p in plan.paths]
    widths = np.array([p.width / 2 for p in plan.paths])
    assert len(ground) > 4 * len(plan.paths)
    assert np.allclose(np.min(np.abs(np.array(off) - widths[:, None]), axis=0), 0, atol=1e-6)
    swarm = renderers_of(twister)[1]
    cols, _table, _ = swarm.read()
    swarm._cols = cols
    assert swarm.pick(3) is cols[3]
    assert swarm.drag_bodies(3).tolist() == [cols[3].foot.id, cols[3].top.id]
    _, mesher = build_model("quadmesher")
    kinds = [type(x).__name__ for x in renderers_of(mesher)]
    assert kinds == ["SceneRenderer", "MeshQualityRenderer"]
    lines, gaps = renderers_of(mesher)[0].read()
    assert lines.shape == (48 + 5 * 4 * 11, 2, 3)  # the floor circle and 20 opening sides
    assert gaps.shape == (0, 2, 3)  # the built-in's gaps all fit whole quads


def test_the_gaps_no_whole_number_of_quads_fits_are_drawn_on_the_sphere(tmp_path):
    """Two windows 20 degrees apart in azimuth on a 3 m sphere, 8-32 degrees up, 1.4
    edge lengths apart at their top corners (2 R cos 32 sin 10 m), their sills 2.3 edge
    lengths up: the scene renderer draws that one gap, an arc between its two ends a
    hundredth of the radius outside the sphere; at an edge length where the gap is 2
    edge lengths, nothing."""
    import json
    import math

    from zora.apps.quadmesher.scene import from_dict, windows_spec

    metres = 2 * 3.0 * math.cos(math.radians(32)) * math.sin(math.radians(10))
    spec = windows_spec(3.0, np.array([0.0, 0.0, 1.0]), metres / 1.4,
                        [(0.0, 20.0, 20.0, 24.0), (40.0, 20.0, 20.0, 24.0)])
    path = tmp_path / "two.json"
    path.write_text(json.dumps(spec))
    _, model = build_model("quadmesher", {"scene": str(path)})
    scene_renderer = renderers_of(model)[0]
    _, gaps = scene_renderer.read()
    misfits = from_dict(spec).misfits()
    assert len(misfits) == 1 and misfits[0].j == 1 and gaps.shape == (11, 2, 3)
    centre = np.array(spec["centre"])
    radii = np.linalg.norm(gaps.reshape(-1, 3) - centre, axis=1)
    np.testing.assert_allclose(radii, 3.03, rtol=1e-9)
    ends = misfits[0].ends
    np.testing.assert_allclose(gaps[0, 0], centre + 1.01 * (ends[0] - centre), atol=1e-9)
    np.testing.assert_allclose(gaps[-1, 1], centre + 1.01 * (ends[1] - centre), atol=1e-9)
    # the ends are the two windows' facing top corners, 0.884 m apart
    assert np.linalg.norm(ends[1] - ends[0]) == pytest.approx(metres, rel=1e-9)
    assert any("gaps that no whole number" in text for _, text in scene_renderer.legend())
    # once drawn, nothing is sent again until the edge length changes
    scene_renderer.gaps._drawn = gaps
    scene_renderer.handle = object()  # as if the static lines were drawn
    assert scene_renderer.read() is None
    model.find("mesher").edge_length = metres / 2.0
    assert scene_renderer.read()[1].shape == (0, 2, 3)


def test_quad_quality_bands_measure_corner_angles():
    from zora.apps.quadmesher.view import angle_deviation

    square = np.array([[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]], dtype=float)
    rhomb = np.array([[[0, 0, 0], [1, 0, 0], [1.5, 0.866, 0], [0.5, 0.866, 0]]])
    assert angle_deviation(square)[0] == pytest.approx(0.0, abs=1e-9)
    assert angle_deviation(rhomb)[0] == pytest.approx(30.0, abs=0.01)


def test_dragging_through_the_viewer_holds_and_releases():

    m = net()
    with viewing(m) as (session, viewer):
        particles = viewer.renderers[0]
        viewer.frame()
        group = m.find("net")
        start = group.positions[20].copy()
        grab = start + np.array([0.01, 0.0, 0.0])
        viewer.drag(particles, "start", 20, grab, grab, (0, -5, 5))
        assert viewer.selected.path == group[20].path
        viewer.drag(particles, "update", 20, grab, grab + np.array([0.4, 0.0, 0.3]), (0, -5, 5))
        np.testing.assert_allclose(group.positions[20], start + np.array([0.4, 0.0, 0.3]))
        assert session.held == [group[20].id]
        viewer.drag(particles, "end", 20, grab, grab, (0, -5, 5))
        assert session.held == []


def test_a_moving_particle_is_held_where_it_was_grabbed_not_where_it_went_since():

    m = net()
    with viewing(m) as (session, viewer):
        particles = viewer.renderers[0]
        viewer.frame()  # what the page shows
        group = m.find("net")
        shown = group.positions[14].copy()
        with session.lock:  # (the frame thread must not draw the new state meanwhile)
            m.run(200)  # a fast run takes the net on before the next frame is drawn
            assert np.linalg.norm(group.positions[14] - shown) > 0.2
            grab = shown + np.array([0.01, 0.0, 0.0])  # the user presses on what is shown
            viewer.drag(particles, "start", 14, grab, grab, (0, -5, 5))
        viewer.drag(particles, "update", 14, grab, grab + np.array([0.3, 0.0, 0.0]),
                    (0, -5, 5))
        # at the pointer, as grabbed (not thrown by how far it fell since the frame)
        np.testing.assert_allclose(group.positions[14], shown + np.array([0.3, 0.0, 0.0]))
        viewer.drag(particles, "end", 14, grab, grab, (0, -5, 5))


def test_shift_drag_pins_and_one_undo_puts_the_model_back_exactly():
    from zora.io import to_bytes

    m = net()
    m.run(50)
    with viewing(m) as (session, viewer):
        before = to_bytes(session.model)
        assert session.undoable is None and session.undo() is None
        particles = viewer.renderers[0]
        viewer.frame()
        group = m.find("net")
        start = group.positions[20].copy()
        drop = start + np.array([0.0, 0.0, 0.5])
        viewer.drag(particles, "start", 20, start, start, (0, -5, 5), pin=True)
        viewer.drag(particles, "update", 20, start, drop, (0, -5, 5), pin=True)
        viewer.drag(particles, "end", 20, start, drop, (0, -5, 5), pin=True)
        assert session.held == [] and group[20].fixed
        session.step(100)
        np.testing.assert_array_equal(group.positions[20], drop)  # pinned where dropped
        assert session.undoable == "pin net[20]"
        assert session.undo() == "pin net[20]"
        assert to_bytes(session.model) == before  # exactly as before the drag
        assert not session.model.find("net")[20].fixed
        assert viewer.renderers[0].component is session.model.find("net")  # redrawn
        assert session.undoable is None


def test_columns_are_dragged_on_the_ground():
    from zora.view.viewer import _on_level

    np.testing.assert_allclose(_on_level(np.array([0.0, 0, 10]), np.array([1.0, 0, 5]), 0.0),
                               [2.0, 0.0, 0.0])
    _, m = build_model("twister")
    with viewing(m) as (session, viewer):
        swarm = next(r for r in viewer.renderers if type(r).__name__ == "SwarmRenderer")
        col = swarm.pick(0)
        foot = np.asarray(col.foot.position)
        top = np.asarray(col.top.position)
        camera = foot + np.array([0.0, -10.0, 10.0])
        viewer.drag(swarm, "start", 0, foot, foot, camera)
        east = np.array([1.0, 0.0, 0.0])
        pointer = camera + 0.98 * (foot + east - camera)  # on the ray to 1 m east of it
        viewer.drag(swarm, "update", 0, foot, pointer, camera)
        np.testing.assert_allclose(np.asarray(col.foot.position), foot + east,
                                   atol=1e-9)
        np.testing.assert_allclose(np.asarray(col.top.position), top + east,
                                   atol=1e-9)
        viewer.drag(swarm, "end", 0, foot, pointer, camera)
        assert session.held == []


def test_headless_runs_never_import_the_gui():
    code = ("import sys, zora; from zora.apps.catalog import build_model; "
            "_, m = build_model('twister'); m.run(3); from zora.io import to_bytes; "
            "to_bytes(m); print(any(k.split('.')[0] == 'viser' or k.startswith('zora.view') "
            "for k in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_view_command_rejects_bad_input_in_one_line():
    from zora.cli import main

    assert main(["view", "no-such-model", "--port", "0"]) == 2
    assert main(["view", "hanging-net", "--set", "rows=-3", "--port", "0"]) == 2
    assert main(["view", "hanging-net", "--port", "80800"]) == 2


def test_the_panels_follow_the_running_model_and_save_and_export(tmp_path):

    m = net()
    with viewing(m) as (session, viewer):
        particle = m.find("net")[14]
        viewer.select(particle)
        assert set(viewer.properties.widgets) == set(particle.properties())
        session.step(30)
        viewer.properties.refresh()
        np.testing.assert_allclose(viewer.properties.widgets["position"].value,
                                   particle.position)
        viewer.run_panel.refresh()
        assert "step** 30" in viewer.run_panel.status.content
        message = viewer.files.save(str(tmp_path / "state.xml"))
        assert message == f"saved {tmp_path / 'state.xml'} (step 30)"
        np.testing.assert_array_equal(load(tmp_path / "state.xml").find("net").positions,
                                      m.find("net").positions)
        assert viewer.files.export("obj", str(tmp_path / "net.obj")).startswith("exported")
        text = (tmp_path / "net.obj").read_text()
        assert text.count("\nv ") == 36  # the springs' lines index the particles
        assert text.count("\nl ") == len(m.find("edges"))
        bad = viewer.files.export("obj", str(tmp_path / "missing" / "net.obj"))
        assert bad.startswith("could not export") and not (tmp_path / "missing").exists()


@pytest.mark.parametrize(("name", "fits", "misfits"),
                         [("twister", {"csv", "ifc", "dxf"}, {"frames-dxf", "cutlist"}),
                          ("quadmesher", {"frames-dxf", "cutlist", "obj"}, set())])
def test_the_export_menu_offers_what_applies_with_the_files_ending(name, fits, misfits):
    """frames-dxf was offered for the Twister, where it fails, and named the file
    ``twister.frames``."""

    _, m = build_model(name)
    with viewing(m) as (session, viewer):
        offered = set(viewer.files.format.options)
        assert fits <= offered and not misfits & offered
        first = viewer.files.format.value
        assert viewer.files.out.value == f"{m.name or 'model'}{viewer.files.suffixes[first]}"
        if name == "quadmesher":
            assert viewer.files.file_name("pavilion.obj", "frames-dxf") == "pavilion.dxf"
            assert viewer.files.file_name("pavilion.dxf", "compas") == "pavilion.json"
        session.close()


def test_reset_redraws_the_new_model():
    from zora.view.viewer import Viewer

    m = net()
    session = Session(m, paused=True)
    viewer = Viewer(session, port=0, fps=100)
    try:
        session.step(20)
        viewer.select(m.find("net")[3])
        session.reset()
        assert viewer.selected is None
        assert all(r.component.model is session.model for r in viewer.renderers)
        viewer.frame()
        np.testing.assert_array_equal(viewer.renderers[0].read()[1],
                                      session.model.find("net").positions)
    finally:
        viewer.close()


def test_close_waits_for_a_reset_being_drawn_and_sends_nothing_after():
    """A Reset clicked as the viewer closes (its handler runs on viser's thread) is drawn
    to its end before the server stops: a page rebuilt after it had stopped was queued on
    a closed connection, never delivered (viser's warning in the browser tests). A reset
    after the close draws nothing."""
    import threading
    import warnings

    from zora.view.viewer import Viewer

    session = Session(net(), paused=True)
    viewer = Viewer(session, port=0, fps=100)
    handle, entered, release, handled = viewer._handle_event, threading.Event(), \
        threading.Event(), []

    def slow(event: str) -> None:  # a reset whose drawing takes long
        entered.set()
        assert release.wait(120)
        handle(event)
        handled.append(not stopped.is_set())  # drawn before the server stopped

    stopped = threading.Event()
    stop = viewer.server.stop
    viewer.server.stop = lambda: (stopped.set(), stop())
    viewer._handle_event = slow
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        resetting = threading.Thread(target=session.reset)
        resetting.start()
        assert entered.wait(120)
        closing = threading.Thread(target=viewer.close)
        closing.start()
        assert wait_until(viewer._stop.is_set)  # the close has begun, and waits
        assert not stopped.is_set()
        release.set()
        resetting.join(120)
        closing.join(120)
        assert handled == [True] and stopped.is_set()  # drawn in full, then stopped
        session.reset()  # no longer listened to: nothing is drawn
        assert len(handled) == 1
    assert not [w for w in caught if "closed connection" in str(w.message)]
    session.close()


def test_an_error_heard_under_the_session_lock_while_a_reset_is_drawn_does_not_block():
    """The session emits "error" holding its lock (a step that diverged), and a reset's
    drawing takes that lock: the viewer holds no lock of its own while it handles an
    event, so neither waits for the other (with one held, the two threads deadlocked)."""
    import threading

    from zora.view.viewer import Viewer

    session = Session(net(), paused=True)
    viewer = Viewer(session, port=0, fps=100)
    handle, entered, release = viewer._handle_event, threading.Event(), threading.Event()

    def slow(event: str) -> None:
        if event == "reset":
            entered.set()
            assert release.wait(120)
            session.lock.acquire()  # as the rebuild's renderers do to read the model
            session.lock.release()
        handle(event)

    viewer._handle_event = slow
    resetting = threading.Thread(target=session.reset, daemon=True)
    resetting.start()
    assert entered.wait(120)

    def diverged() -> None:  # what the simulation thread does when a step diverges
        with session.lock:
            session.error = "step 7: diverged"
            release.set()
            session._emit("error")
            assert wait_until(lambda: not resetting.is_alive(), 1.0) is False  # waits

    erring = threading.Thread(target=diverged, daemon=True)
    erring.start()
    erring.join(120)
    resetting.join(120)
    assert not erring.is_alive() and not resetting.is_alive()
    viewer.close()
    session.close()


def wait_until(condition: Any, timeout: float = 120.0) -> bool:
    """Whether ``condition()`` became true within ``timeout`` seconds (polled)."""
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            return False
        time.sleep(0.01)
    return True


def test_restart_keeps_the_edited_values_and_file_values_forgets_them():
    from zora.apps.quadmesher import quadmesher

    session = Session(quadmesher(), paused=True)
    mesher = session.model.find("mesher")
    assert session.edit(mesher, "split_ratio", 1.2) is None
    assert session.edit(session.model, "dt", 0.005) is None
    assert session.edit(mesher, "split_ratio", 1.25) is None  # the last value counts
    session.step(20)
    assert session.reset(keep_edits=True) == []  # "Restart": regrow with these values
    mesher = session.model.find("mesher")
    assert session.model.step_count == 0
    assert (mesher.split_ratio, session.model.dt) == (1.25, 0.005)
    session.reset(keep_edits=False)  # "Back to the file's values"
    assert (session.model.find("mesher").split_ratio, session.model.dt) == (1.15, 0.01)
    session.reset(keep_edits=True)
    assert session.model.find("mesher").split_ratio == 1.15  # the edits were forgotten
    session.close()


def test_models_say_which_phase_they_are_in(pavilion_state):
    from zora.apps.quadmesher import quadmesher

    model = quadmesher()
    assert model.phases() == {"mesher": "growing"}
    mesher = model.find("mesher")
    mesher.set_property("full_size_at", 0.0)
    model.set_property("time", 1.0)
    assert model.phases() == {"mesher": "waiting for the planes"}
    model.set_property("time", mesher.planes_after + 1.0)
    assert model.phases() == {"mesher": "aligning"}
    model.set_property("time", mesher.planes_after + mesher.edit_time + 0.5)
    mesher.set_property("last_edit", model.time)
    assert model.phases() == {"mesher": "relaxing"}
    assert load(pavilion_state).phases() == {"mesher": "settled"}
    _, twister = build_model("twister")
    assert twister.phases() == {"swarm": "settling"}
    twister.find("swarm").set_property("thinning", "on")  # removing what it does not need
    assert twister.phases() == {"swarm": "thinning"}


def test_plots_run_in_simulated_seconds_with_a_log_scale_over_decades_and_clear_on_reset():
    from zora.view.panels import plot_scales

    assert plot_scales(False)["x"] == {"time": False}  # seconds, not a 1970 date
    assert plot_scales(True)["y"]["distr"] == 3
    with viewing(net()) as (session, viewer):
        plots = viewer.plots
        plots.choice.value = "kinetic_energy_J"
        for _ in range(3):
            session.step(40)
            plots._last = 0.0  # refresh now, not twice a second
            plots.refresh()
        assert plots.plot is not None
        energy = session.history.series("kinetic_energy_J")
        assert plots._log == bool(energy.min() > 0 and energy.max() > 100 * energy.min())
        session.reset()
        end = time.monotonic() + 60  # the frame thread refreshes too: wait for the result
        while plots.plot is not None:  # the old run's curve goes
            assert time.monotonic() < end, "the old run's plot stayed after reset"
            plots._last = 0.0
            plots.refresh()
            time.sleep(0.01)


def test_two_metrics_plot_on_their_own_axes_with_the_targets_the_model_states():

    _, model = build_model("quadmesher")
    with viewing(model) as (session, viewer):
        assert [str(t) for t in model.targets()][:2] == ["edge_length_cv <= 0.12",
                                                         "angle_deviation_mean_deg <= 5.9"]
        plots = viewer.plots
        session.step(60)
        plots._last = 0.0
        plots.refresh()  # the metrics' names reach the menus
        with plots._serial:  # the frame thread refreshes too: one refresh, ours, counts
            plots.choice.value = "edge_length_cv"
            plots.second.value = "angle_deviation_mean_deg"
            session.step(60)
            plots._last = 0.0
            plots.refresh()
            labels = [s["label"] for s in plots.plot.series]
            assert labels == ["simulated time (s)", "edge_length_cv",
                              "target: edge_length_cv <= 0.12", "angle_deviation_mean_deg",
                              "target: angle_deviation_mean_deg <= 5.9"]
            assert [s.get("scale") for s in plots.plot.series[1:]] == ["y", "y", "y2", "y2"]
            np.testing.assert_array_equal(plots.plot.data[2], 0.12)
            assert plots.plot.axes[2]["side"] == 1  # the second metric's axis on the right
            # the first 120 steps of growth are far from the targets, and it says so
            assert "| edge_length_cv <= 0.12 |" in plots.targets_text.content
            assert "**not yet**" in plots.targets_text.content


@pytest.mark.parametrize("view", ["perspective", "top", "front", "side"])
@pytest.mark.parametrize("aspect", [0.6, 1.0, 1.6, 2.5])
def test_the_framing_shows_every_corner_of_the_box(view, aspect):
    from zora.view import camera

    lo, hi = np.array([-3.0, 1.0, 0.0]), np.array([5.0, 2.0, 4.0])
    fov = np.radians(60.0)
    pose = camera.framing(lo, hi, view, fov=fov, aspect=aspect)
    forward = (pose.look_at - pose.position) / np.linalg.norm(pose.look_at - pose.position)
    right = np.cross(forward, pose.up)
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    half_v = np.tan(fov / 2)
    half_h = half_v * aspect
    for corner in np.array(np.meshgrid(*zip(lo, hi, strict=True))).T.reshape(-1, 3):
        d = corner - pose.position
        depth = d @ forward
        assert depth > 0
        assert abs(d @ right) / depth < half_h and abs(d @ up) / depth < half_v
    # and not from absurdly far: the box's sphere fills most of the narrower field
    narrow = min(fov, 2 * np.arctan(half_h))
    distance = np.linalg.norm(pose.position - pose.look_at)
    assert np.linalg.norm(hi - lo) / 2 / distance > 0.8 * np.sin(narrow / 2)


def test_the_grid_steps_in_ones_twos_and_fives_and_growth_is_noticed():
    from zora.view import camera

    assert [camera.grid_scale(e) for e in (0.3, 1.0, 4.0, 9.5, 30.0, 160.0)] == \
        [0.05, 0.1, 0.5, 1.0, 5.0, 20.0]
    assert [camera.length_text(x) for x in (0.005, 0.02, 0.5, 20.0)] == \
        ["5 mm", "2 cm", "0.5 m", "20 m"]
    pose = camera.framing(np.zeros(3), np.full(3, 4.0))
    assert not camera.outgrown(pose, np.zeros(3), np.full(3, 4.0))
    assert not camera.outgrown(pose, np.zeros(3), np.full(3, 4.2))  # within the margin
    assert camera.outgrown(pose, np.zeros(3), np.full(3, 6.0))  # grew by half
    assert camera.outgrown(pose, np.full(3, 3.0), np.full(3, 4.0))  # shrank to a corner
    with pytest.raises(ValueError, match="choose one of perspective, top, front, side"):
        camera.framing(np.zeros(3), np.ones(3), "bottom")


def test_variants_are_kept_compared_and_restored_exactly():
    from zora.io import to_bytes

    _, model = build_model("quadmesher")
    with viewing(model) as (session, viewer):
        panel = viewer.variants
        assert panel.act("Restore", "(none)") == "keep a state first"
        session.step(200)
        a = panel.keep("split 1.15")
        kept_a = to_bytes(session.model)
        assert session.edit(session.model.find("mesher"), "split_ratio", 1.3) is None
        session.reset()  # regrow with 1.3
        session.step(250)
        assert panel.keep("") == "variant 2"
        table = panel.table.content
        assert table.splitlines()[0] == "| | split 1.15 | variant 2 |"
        assert "| edge_length_cv <= 0.12 |" in table and "✗" in table
        assert a == "split 1.15"
        assert panel.act("Restore", "split 1.15") == "restored split 1.15"
        assert to_bytes(session.model) == kept_a  # exactly the kept state
        assert session.model.find("mesher").split_ratio == 1.15
        assert session.edits == {}  # and its edits: a restart regrows this variant
        assert viewer.renderers[0].component.model is session.model  # redrawn
        session.restore("variant 2")
        assert session.model.find("mesher").split_ratio == 1.3
        assert session.model.step_count == 250
        with pytest.raises(KeyError, match="no variant called 'c'"):
            session.restore("c")


def test_fit_frames_from_where_the_user_looks_and_views_from_their_own_side():
    from zora.view import camera

    lo, hi = np.zeros(3), np.full(3, 2.0)
    mine = np.array([0.0, -1.0, 1.0])
    pose = camera.framing(lo, hi, "top", direction=mine)
    seen_from = pose.position - pose.look_at
    np.testing.assert_allclose(seen_from / np.linalg.norm(seen_from), mine / np.sqrt(2))
    top = camera.framing(lo, hi, "top")
    assert (top.position - top.look_at)[2] > 0.99 * np.linalg.norm(top.position - top.look_at)
