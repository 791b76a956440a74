"""The GUI in a real browser: Playwright drives Debian's chromium with software WebGL.

Assertions are on the model's state and on the client's three.js scene (read through
three.js's devtools hook), never on pixel timing. Screenshots of each application go to
``test-artifacts/``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from zora.apps.catalog import build_model
from zora.physics.rotation import rotate
from zora.view.session import Session
from zora.view.viewer import Viewer

# slow (a page per test); spread over the xdist workers like any test, each worker's
# browser serving the pages it opens (conftest runs them first, one after another)
pytestmark = pytest.mark.slow

CHROMIUM = os.environ.get("ZORA_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--no-sandbox",
        "--disable-background-networking", "--disable-component-update",
        "--disable-default-apps", "--no-first-run"]
W, H = 1280, 800
ARTIFACTS = Path(__file__).resolve().parent.parent / "test-artifacts"

# three.js announces every Scene it creates to __THREE_DEVTOOLS__; keep them for the tests
HOOK = """
window.__zoraScenes = [];
window.__THREE_DEVTOOLS__ = new EventTarget();
window.__THREE_DEVTOOLS__.addEventListener('observe', e => {
  if (e.detail && e.detail.isScene) window.__zoraScenes.push(e.detail);
});
"""

SCENE_OBJECTS = """() => {
  const out = [];
  for (const s of window.__zoraScenes) s.traverse(o => {
    if (!o.visible) return;
    if (o.isInstancedMesh) out.push(['instances', o._instancesCount ?? o.count]);
    else if (o.type === 'LineSegments2')
      out.push(['segments', o.geometry.attributes.instanceStart.count]);
    else if (o.isMesh && o.geometry && o.geometry.index)
      out.push(['triangles', o.geometry.index.count / 3,
                o.geometry.attributes.position.count]);
  });
  return out;
}"""


@pytest.fixture(scope="module")
def browser():
    playwright = pytest.importorskip("playwright.sync_api")
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: ./test.sh installs it (scripts/browser.sh)")
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        yield b
        b.close()


@pytest.fixture
def open_view(browser):
    opened: list[tuple[Session, Viewer]] = []
    pages = []

    def open_(model, paused: bool = True, steps_per_frame: int = 1):
        session = Session(model, paused=paused, steps_per_frame=steps_per_frame)
        # plain lighting: the environment map costs software WebGL most of each frame;
        # 10 frames a second, not 30: the page's updates cost the browser's software
        # WebGL most of its time (the browser tests alone: 169 CPU-s, 209 at 30)
        viewer = Viewer(session, port=0, lighting="plain", fps=10.0)
        session.start()
        opened.append((session, viewer))
        page = browser.new_page(viewport={"width": W, "height": H})
        page.set_default_timeout(180_000)  # a loaded machine may take long over a click
        page.add_init_script(HOOK)
        page.goto(viewer.url)
        page.wait_for_selector("canvas", timeout=60_000)
        pages.append(page)
        wait_for(lambda: viewer.server.get_clients(), "the browser to connect")
        return session, viewer, page

    yield open_
    for page in pages:
        page.close()
    for session, viewer in opened:
        session.close()
        viewer.close()


def wait_for(condition: Callable[[], object], what: str, timeout: float = 60.0,
             fail: bool = True) -> object:
    """Poll ``condition`` until it holds (its value) or ``timeout`` seconds pass (an
    assertion error, or None with ``fail=False``)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    if fail:
        raise AssertionError(f"timed out waiting for {what}")
    return None


def wait_frames(viewer: Viewer, count: int = 5) -> None:
    """Wait until the viewer has sent ``count`` more frames (its bindings follow them)."""
    start = viewer.frames
    wait_for(lambda: viewer.frames >= start + count, f"{count} frames")


def type_until(field, text: str, condition: Callable[[], object], what: str,
               enter: bool = True) -> None:
    """Type ``text`` into ``field`` until ``condition`` holds: typing into an input the
    browser is re-mounting is lost, so a busy machine may need it typed again (three
    tries of 20 s, then the full limit)."""
    for _attempt in range(3):
        field.fill(text)
        if enter:
            field.press("Enter")
        if wait_for(condition, what, timeout=20.0, fail=False):
            return
    wait_for(condition, what)


def click_until(button, condition: Callable[[], object], what: str) -> None:
    """Click ``button`` until ``condition`` holds: a click on a button the page is
    re-mounting (its panel redrawn after an edit) is lost, so a busy machine may need it
    clicked again (three tries of 20 s, then the full limit). For buttons whose second
    click does what the first did."""
    for _attempt in range(3):
        button.click()
        if wait_for(condition, what, timeout=20.0, fail=False):
            return
    wait_for(condition, what)


def scene_objects(page) -> list[tuple]:
    """What the client's three.js scene holds: (kind, count[, vertices]) per object."""
    return [tuple(x) for x in page.evaluate(SCENE_OBJECTS)]


def project(viewer: Viewer, point: np.ndarray) -> tuple[float, float]:
    """Pixel coordinates of a world point (m) in the page, from the client's camera."""
    cam = next(iter(viewer.server.get_clients().values())).camera
    q = np.asarray(cam.wxyz, dtype=float) * np.array([1.0, -1.0, -1.0, -1.0])
    x, y, z = rotate(q, np.asarray(point, dtype=float) - np.asarray(cam.position))
    f = (H / 2) / np.tan(cam.fov / 2)
    return W / 2 + f * x / z, H / 2 + f * y / z


def shoot(page, name: str) -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    page.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")
    # (that hides viser's notice that WebGL runs in software); software WebGL on a busy
    # machine may take long over a frame: a generous limit, not a fixed wait
    wait_for(lambda: page.evaluate("""() => [...document.querySelectorAll(
        '.mantine-Notifications-root')].every(e => getComputedStyle(e).display === 'none')"""),
        "the notice to hide")
    page.screenshot(path=str(ARTIFACTS / f"{name}.png"), timeout=180_000)


def test_page_loads_with_webgl_and_the_model_in_the_scene(open_view):
    _, model = build_model("hanging-net")
    _session, _viewer, page = open_view(model)
    webgl = page.evaluate("""() => [...document.querySelectorAll('canvas')].some(c =>
        c.width > 0 && (c.getContext('webgl2') || c.getContext('webgl')) !== null)""")
    assert webgl
    particles = len(model.find("net"))
    springs = len(model.find("edges"))
    want = {("instances", particles), ("segments", springs)}
    wait_for(lambda: want <= set(scene_objects(page)), "the net in the client's scene")
    assert page.get_by_text("net · ParticleGroup · 400").count() == 1
    wait_for(lambda: page.get_by_text(f"ZORA · {model.name}").count() >= 1,
             "the panel's label naming the model", timeout=180.0)


def test_a_property_changed_in_the_page_reaches_the_model(open_view):
    _, model = build_model("hanging-net")
    _session, viewer, page = open_view(model)
    drag = model.find("drag")
    page.get_by_role("button", name="drag · ViscousDrag").click()
    field = field_of(page, "coefficient [N s/m]")
    wait_for(lambda: field.count() == 1, "the property editor")
    # the panel is built widget by widget; a busy browser may still be mounting it
    wait_frames(viewer)
    wait_for(lambda: field.count() == 1 and field.input_value() == f"{drag.coefficient:g}",
             "the field to show the model's value")
    type_until(field, "2.5", lambda: drag.coefficient == 2.5, "the edit to reach the model")
    field.fill("-4")  # below the minimum: refused with the reason, nothing changes
    field.press("Enter")
    wait_for(lambda: page.get_by_text("Not changed").count() == 1, "the refusal")
    assert drag.coefficient == 2.5
    assert page.get_by_text("is below the minimum").count() == 1
    wait_for(lambda: field.input_value() == "2.5", "the field to show the model's value")


def test_dragging_a_particle_moves_it_in_the_model(open_view):
    _, model = build_model("hanging-net")
    session, viewer, page = open_view(model, paused=True)
    net = model.find("net")
    wait_for(lambda: ("instances", len(net)) in scene_objects(page), "the particles")
    initial = np.asarray(viewer.server.initial_camera.position)
    wait_for(lambda: np.allclose(next(iter(viewer.server.get_clients().values())).camera.position,
                                 initial, atol=1e-3), "the client to report its camera")
    wait_frames(viewer)  # the drag bindings follow the objects
    i = 10 * 20 + 10
    start = net.positions[i].copy()
    u, v = project(viewer, start)
    page.mouse.move(u, v)
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(u + 10 * k, v, steps=2)
        time.sleep(0.05)
    wait_for(lambda: session.held == [net[i].id], "the particle to be held")
    session.play()  # the simulation runs while the particle is held at the pointer
    wait_for(lambda: session.steps_taken > 100, "steps while dragging")
    held_at = net.positions[i].copy()
    assert np.linalg.norm(held_at - start) > 0.5  # moved to the pointer, to the right
    u2, v2 = project(viewer, held_at)
    assert abs(u2 - (u + 100)) < 15 and abs(v2 - v) < 15
    neighbour = net.positions[i + 1].copy()
    steps = session.steps_taken
    wait_for(lambda: session.steps_taken > steps + 20, "more steps while held")
    np.testing.assert_array_equal(net.positions[i], held_at)  # held while running
    page.mouse.up()
    wait_for(lambda: session.held == [], "the release")
    assert viewer.selected is not None and viewer.selected.path == net[i].path
    wait_for(lambda: not np.array_equal(net.positions[i], held_at), "free again, it moves")
    assert not np.array_equal(net.positions[i + 1], neighbour)


@pytest.mark.parametrize("name, steps, objects", [
    ("twister", 400, "instances"),
    ("quadmesher", 800, "triangles"),
])
def test_applications_in_the_gui(open_view, name, steps, objects):
    _, model = build_model(name)
    model.run(steps)  # far enough for a picture of the process
    session, viewer, page = open_view(model, paused=True, steps_per_frame=5)
    if name == "twister":
        count = len(model.find("swarm").column_list()[0])
        wait_for(lambda: ("instances", count) in scene_objects(page), "one cylinder per column")
    else:
        mesher = model.find("mesher")
        quads, nodes = len(mesher.mesh.face_array()), len(mesher.nodes)
        wait_for(lambda: sum(o[1] for o in scene_objects(page)
                             if o[0] == "triangles" and o[2] == nodes) == 2 * quads,
                 "two triangles per quad")
        assert ("instances", nodes) in scene_objects(page)
    # the status line names the phase the model reports
    phase = {"twister": "swarm: settling", "quadmesher": "mesher: growing"}[name]
    wait_for(lambda: page.get_by_text(phase).count() >= 1, f"the status line to say {phase}")
    session.play()
    wait_for(lambda: session.steps_taken > 50, "the simulation to run")
    wait_frames(viewer)
    shoot(page, f"view-{name}")
    assert (ARTIFACTS / f"view-{name}.png").stat().st_size > 10_000
    if name == "quadmesher":  # "Restart" regrows with the values edited since
        assert session.edit(session.model.find("mesher"), "split_ratio", 1.2) is None
        click_until(page.get_by_role("button", name="Restart"),
                    lambda: session.model.step_count == steps and not session.playing,
                    "the restart from the first state")
        assert session.model.find("mesher").split_ratio == 1.2
        click_until(page.get_by_role("button", name="Back to the file's values"),
                    lambda: session.model.find("mesher").split_ratio == 1.15,
                    "the file's values")


def test_a_column_is_picked_and_dragged_along_the_ground(open_view):
    _, model = build_model("twister")
    model.run(300)
    session, viewer, page = open_view(model, paused=True)
    swarm = model.find("swarm")
    cols = swarm.column_list()[0]
    wait_for(lambda: ("instances", len(cols)) in scene_objects(page), "the columns")
    initial = np.asarray(viewer.server.initial_camera.position)
    wait_for(lambda: np.allclose(next(iter(viewer.server.get_clients().values())).camera.position,
                                 initial, atol=1e-3), "the client to report its camera")
    wait_frames(viewer)
    # the column nearest the middle of the view, grabbed at mid-height
    mids = [(np.asarray(c.foot.position) + np.asarray(c.top.position)) / 2 for c in cols]
    screen = [project(viewer, p) for p in mids]
    k = int(np.argmin([np.hypot(u - W / 3, v - H / 2) for u, v in screen]))
    column, (u, v) = cols[k], screen[k]
    page.mouse.click(u, v)
    wait_for(lambda: viewer.selected is column, "the column to be selected")
    wait_for(lambda: page.get_by_text("diameter [m]").count() == 1, "its properties")
    foot = np.asarray(column.foot.position).copy()
    page.mouse.move(u, v)
    page.mouse.down()
    for step in range(1, 11):
        page.mouse.move(u - 6 * step, v + 3 * step, steps=2)
        time.sleep(0.05)
    wait_for(lambda: sorted(session.held) == sorted([column.foot.id, column.top.id]),
             "the column to be held")
    wait_for(lambda: np.linalg.norm(np.asarray(column.foot.position)[:2] - foot[:2]) > 0.3,
             "the column to slide across the ground")
    moved = np.asarray(column.foot.position)
    assert moved[2] == pytest.approx(foot[2], abs=1e-9)  # and stayed on it
    page.mouse.up()
    wait_for(lambda: session.held == [], "the release")


def test_a_mesh_node_is_dragged_and_the_mesh_follows(open_view):
    _, model = build_model("quadmesher")
    model.run(1500)
    session, viewer, page = open_view(model, paused=True)
    nodes = model.find("mesher").nodes
    wait_for(lambda: ("instances", len(nodes)) in scene_objects(page), "the nodes")
    initial = np.asarray(viewer.server.initial_camera.position)
    wait_for(lambda: np.allclose(next(iter(viewer.server.get_clients().values())).camera.position,
                                 initial, atol=1e-3), "the client to report its camera")
    wait_frames(viewer)
    # the node facing the camera most directly (nothing in front of it)
    centre = model.find("mesher").scene().centre
    towards = (initial - centre) / np.linalg.norm(initial - centre)
    out = (nodes.positions - centre) / np.linalg.norm(nodes.positions - centre, axis=1)[:, None]
    i = int(np.argmax(out @ towards))
    start = nodes.positions[i].copy()
    u, v = project(viewer, start)
    page.mouse.move(u, v)
    page.mouse.down()
    for step in range(1, 9):
        page.mouse.move(u + 8 * step, v - 4 * step, steps=2)
        time.sleep(0.05)
    wait_for(lambda: session.held == [nodes[i].id], "the node to be held")
    session.play()
    neighbours = model.find("edges").pairs
    j = int(neighbours[neighbours[:, 0] == i][0, 1]) if (neighbours[:, 0] == i).any() \
        else int(neighbours[neighbours[:, 1] == i][0, 0])
    held, neighbour = nodes[i], nodes[j]  # handles follow their bodies through edits
    before = np.asarray(neighbour.position).copy()
    wait_for(lambda: session.steps_taken > 50, "steps while dragging")
    assert np.linalg.norm(np.asarray(held.position) - start) > 0.1  # moved with the pointer
    assert np.linalg.norm(np.asarray(neighbour.position) - before) > 1e-3  # the mesh follows
    page.mouse.up()
    wait_for(lambda: session.held == [], "the release")


def client_camera(viewer: Viewer):
    return next(iter(viewer.server.get_clients().values())).camera


def camera_at_rest(cam, still: float = 1.0) -> np.ndarray:
    """The page's camera position once it has not changed for ``still`` seconds."""
    seen = [np.asarray(cam.position).copy(), time.monotonic()]

    def rested() -> bool:
        now = np.asarray(cam.position)
        if not np.array_equal(now, seen[0]):
            seen[:] = [now.copy(), time.monotonic()]
        return time.monotonic() - seen[1] >= still

    wait_for(rested, "the camera to come to rest")
    return seen[0]


def camera_at(cam, pose) -> bool:
    """True once the page reports a camera at ``pose`` (position and target: the two
    arrive as separate messages)."""
    return bool(cam._state.update_timestamp) and np.allclose(
        cam.position, pose.position, atol=1e-3) and np.allclose(
        cam.look_at, pose.look_at, atol=1e-3)


def test_the_camera_frames_the_growing_model_until_the_user_moves_it(open_view):
    _, model = build_model("quadmesher")
    session, viewer, page = open_view(model, paused=True, steps_per_frame=10)
    wait_for(lambda: page.title() == "ZORA · quadmesher", "the tab to name the model")
    cam = client_camera(viewer)
    wait_for(lambda: cam._state.update_timestamp and np.allclose(
        cam.position, viewer.framed.position, atol=1e-3), "the page to open framed")
    first = viewer.framed.radius
    # a ground grid with its scale, and a legend for the quads' colours
    wait_for(lambda: page.get_by_text("quad corners off 90 deg by 0-5 deg").count() == 1,
             "the legend")
    assert page.get_by_text("Ground grid: cells of").count() == 1
    session.play()
    # the sphere grows out of the first view: the camera steps back with it
    wait_for(lambda: viewer.framed.radius > 1.3 * first, "the view to follow the growth",
             timeout=180)
    wait_for(lambda: camera_at(cam, viewer.framed), "the page's camera to move with it",
             timeout=60)
    assert viewer.follow
    # the user orbits: the camera stops following
    wait_for(lambda: time.monotonic() - viewer._moved_camera[next(iter(
        viewer.server.get_clients()))][0] > 2.0, "the last automatic move to settle")
    page.mouse.move(60, 600)
    page.mouse.down()
    page.mouse.move(260, 560, steps=10)
    page.mouse.up()
    wait_for(lambda: not viewer.follow, "the camera to stop following the model")
    wait_for(lambda: not page.get_by_label("frame as it grows").is_checked(),
             "the checkbox to say so")
    held = camera_at_rest(cam)  # the orbit glides on a moment after the mouse is up
    framed = viewer.framed
    wait_for(lambda: model.find("mesher").radius > 1.5, "more growth", timeout=180)
    assert viewer.framed is framed  # nothing was framed again
    assert np.allclose(cam.position, held, atol=1e-6)
    # Fit: the whole model again, seen from where the user looks now
    session.pause()
    mine = camera_at_rest(cam) - np.asarray(cam.look_at)
    click_until(page.get_by_role("button", name="Fit"),
                lambda: viewer.follow and viewer.framed is not framed, "the fit")
    wait_for(lambda: camera_at(cam, viewer.framed), "the camera to take the fit")
    now = np.asarray(cam.position) - np.asarray(cam.look_at)
    assert np.dot(now, mine) / np.linalg.norm(now) / np.linalg.norm(mine) > 0.999
    # Top: from above the middle of the model, following again
    fitted = viewer.framed
    # (the view is named before its framing is made: wait for the new framing itself)
    click_until(page.get_by_role("button", name="Top"),
                lambda: viewer.view == "top" and viewer.follow and viewer.framed is not fitted,
                "the top view")
    wait_for(lambda: camera_at(cam, viewer.framed), "the camera above the model")
    look = np.asarray(cam.position) - np.asarray(cam.look_at)
    assert look[2] > 0.99 * np.linalg.norm(look)
    wait_for(lambda: page.get_by_label("frame as it grows").is_checked(), "the checkbox")
    shoot(page, "view-top")



def row_of(page, label: str):
    """The editor row whose label reads ``label`` (a text box has no id to label)."""
    return page.locator("label").filter(has_text=label).first.locator(
        "xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]")


def field_of(page, label: str):
    """The text box of the editor row labelled ``label``."""
    return row_of(page, label).locator("input:not([type=hidden])")


def slider_of(page, label: str):
    """The thumb of the slider labelled ``label`` and the number box beside it."""
    row = row_of(page, label)
    return row.get_by_role("slider"), row.locator("input:not([type=hidden])")


def test_ranged_numbers_slide_and_others_are_typed_exactly(open_view):
    _, model = build_model("quadmesher")
    _session, viewer, page = open_view(model, paused=True)
    mesher = model.find("mesher")
    viewer.select(mesher)  # as a click on the mesh does
    wait_for(lambda: page.locator("label", has_text="split_ratio").count() == 1, "the editor")
    wait_frames(viewer)
    thumb, box = slider_of(page, "split_ratio")
    assert thumb.get_attribute("aria-valuenow") == "1.15"
    for _attempt in range(3):  # a key pressed on a slider being re-mounted is lost
        thumb.press("ArrowRight")  # one step: a thousandth of the range 1-10
        if wait_for(lambda: mesher.split_ratio != 1.15, "the slider's edit", timeout=20.0,
                    fail=False):
            break
    wait_for(lambda: mesher.split_ratio == pytest.approx(1.151), "the slider's edit")
    type_until(box, "1.2", lambda: mesher.split_ratio == pytest.approx(1.2),
               "the typed slider edit")  # or typed beside it
    # no upper bound: typed, and 1e9 is a billion (a number box reads it as 19)
    stiffness = field_of(page, "plane_stiffness [N/m]")
    wait_for(lambda: stiffness.input_value() == "40", "the typed number's field")
    type_until(stiffness, "1e9", lambda: mesher.plane_stiffness == 1e9, "the typed edit",
               enter=False)  # set once the text rests
    # not a number (yet): refused once it rests, the field restored (typed again if the
    # field was being re-mounted: it timed out once in a fresh clone's full run)
    type_until(stiffness, "1e", lambda: page.get_by_text("'1e' is not a number").count() >= 1,
               "the refusal", enter=False)
    wait_for(lambda: stiffness.input_value() == "1000000000", "the model's value back")
    assert mesher.plane_stiffness == 1e9
    # state that is not a parameter is shown, not edited
    assert field_of(page, "last_check [s]").is_disabled()
    shoot(page, "view-editor")


def test_a_rule_between_two_properties_refuses_in_the_gui_as_in_the_api(open_view):
    _, model = build_model("twister")
    _session, viewer, page = open_view(model, paused=True)
    swarm = model.find("swarm")
    viewer.select(swarm)
    wait_for(lambda: page.locator("label", has_text="min_diameter").count() == 1, "the editor")
    wait_frames(viewer)
    _thumb, box = slider_of(page, "min_diameter")
    type_until(box, "2", lambda: page.get_by_text("must not exceed max_diameter").count() == 1,
               "the swarm's own refusal")
    assert swarm.min_diameter == 0.25
    with pytest.raises(ValueError, match="must not exceed max_diameter"):
        swarm.min_diameter = 2.0  # the same words from the Python API


def test_the_tree_keeps_its_folders_while_counts_change_and_reveals_a_pick(open_view):
    _, model = build_model("twister")
    session, viewer, page = open_view(model, paused=True, steps_per_frame=5)
    swarm = model.find("swarm")
    columns = swarm.find("columns")
    wait_for(lambda: page.get_by_text(f"columns · Group · {len(columns)}").count() == 1,
             "the columns' folder")
    page.get_by_text("swarm · ColumnSwarm · 3").click()  # the user opens a folder
    wait_for(lambda: page.get_by_role("button", name="select swarm").is_visible(),
             "the open folder")
    rebuilds, count = viewer.tree.rebuilds, len(columns)
    session.play()
    wait_for(lambda: len(columns) != count, "columns to split or die", timeout=180)
    session.pause()
    wait_for(lambda: page.get_by_text(f"columns · Group · {len(columns)}").count() == 1,
             "the count to change in place")
    assert viewer.tree.rebuilds == rebuilds  # the folders were not rebuilt ...
    assert page.get_by_role("button", name="select swarm").is_visible()  # ... and stay open
    # a column picked in the 3D view is shown in the tree, with its index
    wait_frames(viewer)
    cols = swarm.column_list()[0]
    wait_for(lambda: ("instances", len(cols)) in scene_objects(page), "the columns")
    initial = np.asarray(viewer.server.initial_camera.position)
    wait_for(lambda: np.allclose(client_camera(viewer).position, initial, atol=1e-3),
             "the client to report its camera")
    wait_frames(viewer)
    mids = [(np.asarray(c.foot.position) + np.asarray(c.top.position)) / 2 for c in cols]
    screen = [project(viewer, p) for p in mids]
    k = int(np.argmin([np.hypot(u - W / 3, v - H / 2) for u, v in screen]))
    page.mouse.click(*screen[k])
    wait_for(lambda: viewer.selected is cols[k], "the column to be selected")
    index = list(columns.members).index(cols[k])
    wait_for(lambda: page.get_by_text(f"twister / swarm / columns / column[{index}]").count()
             >= 1, "its indexed path in the tree and the editor")
    wait_for(lambda: page.get_by_role("button", name="select columns").is_visible(),
             "the folders above it open")
    assert viewer.tree.pickers[columns.uid].value == index
    shoot(page, "view-tree")


def test_the_plots_show_two_metrics_and_their_targets_in_the_page(open_view):
    _, model = build_model("quadmesher")
    model.run(600)
    session, viewer, page = open_view(model, paused=True, steps_per_frame=10)
    page.get_by_text("Metrics", exact=True).click()  # open the folder
    wait_for(lambda: "edge_length_cv" in viewer.plots.choice.options, "the metrics' names")
    viewer.plots.choice.value = "edge_length_cv"
    viewer.plots.second.value = "angle_deviation_mean_deg"
    session.play()
    wait_for(lambda: viewer.plots.plot is not None and len(viewer.plots.plot.series) == 5,
             "the two metrics and their targets", timeout=120)
    wait_for(lambda: page.locator(".uplot canvas").count() >= 1, "the plot in the page")
    wait_for(lambda: page.get_by_text("edge_length_cv <= 0.12").count() >= 1,
             "the target in the targets' table")
    session.pause()
    page.set_viewport_size({"width": W, "height": 1400})  # the whole panel in the picture
    page.evaluate("() => document.querySelector('.uplot').scrollIntoView({block: 'end'})")
    shoot(page, "view-plots")


def test_saves_exports_and_variants_download_with_one_click(open_view, tmp_path):
    import trimesh

    from zora.io import load, to_bytes

    _, model = build_model("hanging-net")
    model.run(100)
    session, viewer, page = open_view(model, paused=True)
    viewer.files.path.value = str(tmp_path / "hanging-net-state.xml")
    page.get_by_text("Save and export", exact=True).click()
    with page.expect_download(timeout=120_000) as download:
        page.get_by_role("button", name="Save state").click()
    assert download.value.suggested_filename == "hanging-net-state.xml"
    got = tmp_path / "downloaded.xml"
    download.value.save_as(got)
    assert to_bytes(load(got)) == to_bytes(session.model)  # the whole state, exactly
    viewer.files.format.value = "obj"
    wait_for(lambda: viewer.files.out.value == "hanging-net.obj", "the file's ending")
    viewer.files.out.value = str(tmp_path / "hanging-net.obj")
    with page.expect_download(timeout=120_000) as download:
        page.get_by_role("button", name="Export").click()
    assert download.value.suggested_filename == "hanging-net.obj"
    download.value.save_as(tmp_path / "got.obj")
    lines = trimesh.load(tmp_path / "got.obj", process=False)  # the springs, as a path
    assert len(lines.vertices) == len(model.find("net"))
    page.get_by_text("Variants", exact=True).click()
    page.get_by_role("button", name="Keep this state").click()
    wait_for(lambda: "variant 1" in session.snapshots, "the variant to be kept")
    wait_for(lambda: page.get_by_text("variant 1").count() >= 1, "its column in the table")
    with page.expect_download(timeout=120_000) as download:
        page.get_by_role("button", name="Download").click()
    assert download.value.suggested_filename == "variant-1.xml"
    download.value.save_as(tmp_path / "variant.xml")
    assert to_bytes(load(tmp_path / "variant.xml")) == session.snapshots["variant 1"].data


def test_shift_drag_pins_a_particle_and_undo_takes_it_back(open_view):
    _, model = build_model("hanging-net")
    model.run(400)  # the net has sagged: what is drawn has left where it started
    session, viewer, page = open_view(model, paused=True)
    net = model.find("net")
    wait_for(lambda: ("instances", len(net)) in scene_objects(page), "the particles")
    cam = client_camera(viewer)
    wait_for(lambda: cam._state.update_timestamp and np.allclose(
        cam.position, viewer.framed.position, atol=1e-3), "the client to report its camera")
    wait_frames(viewer)
    i = 10 * 20 + 10
    start = net.positions[i].copy()
    u, v = project(viewer, start)
    page.keyboard.down("Shift")
    page.mouse.move(u, v)
    page.mouse.down()
    for k in range(1, 9):
        page.mouse.move(u, v - 8 * k, steps=2)
        time.sleep(0.05)
    wait_for(lambda: session.held == [net[i].id], "the particle to be held")
    wait_for(lambda: any(o[0] == "points" for o in page.evaluate(
        "() => { const out = []; for (const s of window.__zoraScenes) s.traverse(o => {"
        " if (o.visible && o.isPoints) out.push(['points']); }); return out; }")),
        "the held particle to be marked")
    page.mouse.up()
    page.keyboard.up("Shift")
    wait_for(lambda: session.held == [] and net[i].fixed, "the particle to be pinned")
    dropped = net.positions[i].copy()
    assert dropped[2] > start[2] + 0.2  # lifted, and left there
    session.step(50)
    np.testing.assert_array_equal(net.positions[i], dropped)
    undo = page.get_by_role("button", name=f"Undo pin {net[i].name}")
    wait_for(lambda: undo.count() == 1, "the undo button to name the pin")
    undo.click()
    wait_for(lambda: not session.model.find("net")[i].fixed, "the undo")
    assert session.model.step_count == 400
    np.testing.assert_array_equal(session.model.find("net").positions[i], start)
