"""The time step against the model's stiffness: each integrator's limit on the test
oscillator (analytic where there is a closed form, and by running the engine on both sides
of it), and a step too long refused before a run, from Python, the CLI, the GUI session,
a sweep and ``zora validate``, in one line that names the relation and what to set."""

from __future__ import annotations

import math

import numpy as np
import pytest

import zora
from zora.apps.catalog import build_model
from zora.cli import EXIT_USAGE, main
from zora.physics.stability import stable_steps
from zora.view.session import Session

INTEGRATORS = ["semi-implicit-euler", "velocity-verlet", "rk4"]


def pair(integrator: str, drag: float = 0.0, k: float = 50.0) -> zora.Model:
    """Two free 1 kg bodies on a spring stretched by 0.1 m; uniform drag (N s/m)."""
    m = zora.Model(dt=1e-3, integrator=integrator)
    a = m.add(zora.Particle(position=(0, 0, 0)))
    b = m.add(zora.Particle(position=(1.1, 0, 0)))
    m.add(zora.Spring(a, b, stiffness=k, rest_length=1.0))
    if drag:
        m.add(zora.ViscousDrag(m, coefficient=drag))
    return m


def growth(m: zora.Model, steps: int = 3000) -> float:
    """The largest |length - rest| (m) over the last 200 of ``steps`` steps (taken one by
    one, so with no check) over the largest in the first 200: at most 1 when the motion
    stays bounded, inf if the state became non-finite."""
    stretch = []
    try:
        for _ in range(steps):
            m.step()
            pos = m.world.bodies.col("pos")
            stretch.append(abs(float(np.linalg.norm(pos[1] - pos[0])) - 1.0))
    except zora.SimulationDiverged:
        return math.inf
    return max(stretch[-200:]) / max(stretch[:200])


def test_closed_forms():
    lam = np.array([100.0, 100.0, 4.0])
    gam = np.array([0.0, 3.0, 0.0])
    euler = stable_steps("semi-implicit-euler", lam, gam)
    # symplectic Euler: omega^2 h^2 + 2 gamma h < 4
    np.testing.assert_allclose(euler, (-gam + np.sqrt(gam ** 2 + 4 * lam)) / lam, rtol=1e-8)
    verlet = stable_steps("velocity-verlet", lam[:1], gam[:1])
    np.testing.assert_allclose(verlet, 2 / 10.0, rtol=1e-8)  # omega h < 2
    rk4 = stable_steps("rk4", lam[:1], gam[:1])
    np.testing.assert_allclose(rk4, 2 * math.sqrt(2) / 10.0, rtol=1e-8)  # on the imaginary axis
    drag_only = stable_steps("semi-implicit-euler", np.array([0.0]), np.array([4.0]))
    np.testing.assert_allclose(drag_only, 0.5, rtol=1e-8)  # |1 - gamma h| < 1
    assert np.isinf(stable_steps("rk4", np.array([0.0]), np.array([0.0]))).all()


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("drag", [0.0, 3.0])
def test_the_limit_divides_bounded_from_growing_runs(integrator, drag):
    """3 % below the limit the motion stays bounded; 10 % above it grows."""
    limit = pair(integrator, drag).step_limits().unstable_above
    omega2 = 50.0 * 2
    assert limit.rate == pytest.approx(omega2) and limit.drag_rate == pytest.approx(drag)
    below, above = pair(integrator, drag), pair(integrator, drag)
    below.dt, above.dt = 0.97 * limit.seconds, 1.1 * limit.seconds
    assert growth(below) <= 1.001  # (the peaks of a bounded orbit, sampled)
    assert growth(above) > 1.5


def test_run_refuses_a_step_too_long_and_takes_no_step():
    m = pair("semi-implicit-euler", k=1e4)
    m.dt = 0.05  # omega = 141 rad/s: 2 / omega = 0.014 s
    before = m.world.bodies.col("pos").copy()
    with pytest.raises(zora.UnstableStep) as info:
        m.run(10)
    text = str(info.value)
    assert "\n" not in text and "Spring" in text and "10000 N/m" in text
    assert "at most 0.014 s" in text and "substeps to at least 4" in text
    assert m.step_count == 0 and np.array_equal(m.world.bodies.col("pos"), before)
    m.substeps = 4  # what the message says is enough
    assert m.run(10).steps == 10
    m.substeps, m.dt = 1, 0.014
    assert m.run(10).steps == 10


def test_a_step_between_the_bounds_is_a_note_not_a_refusal():
    _, m = build_model("hanging-net")
    assert not [n for n in m.notes() if "dt" in n]
    limits = m.step_limits()
    assert limits.stable_below.seconds < limits.unstable_above.seconds
    m.dt = 0.5 * (limits.stable_below.seconds + limits.unstable_above.seconds)
    notes = [n for n in m.notes() if "may be too long" in n]
    assert len(notes) == 1 and "hanging-net/edges" in notes[0]
    m.check_step()  # not refused


def test_the_twister_shaking_at_a_long_step_is_refused(capsys, tmp_path):
    """dt = 0.3 s used to run to the end with 30,000 J of shaking and no word."""
    out = tmp_path / "state.xml"
    out.write_text("kept")
    code = main(["run", "twister", "--set", "dt=0.3", "--steps", "10", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE and err.count("\n") == 1 and "Traceback" not in err
    assert "AxisSpring" in err and "dt = 0.3 s is too long" in err and "at most 0.16 s" in err
    assert out.read_text() == "kept"


def test_validate_names_the_file_and_the_step(tmp_path, capsys):
    _, m = build_model("hanging-net", {"rows": "4", "cols": "4"})
    m.dt = 0.5
    path = tmp_path / "net.xml"
    zora.save(m, path)
    assert main(["validate", str(path)]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and "too long" in err


def test_the_gui_session_refuses_the_edit_and_the_play():
    _, m = build_model("hanging-net", {"rows": "4", "cols": "4"})
    session = Session(m, paused=True)
    message = session.edit(m, "dt", 0.5)
    assert message is not None and "too long" in message and m.dt == 0.005
    assert ("model", "dt") not in {(p, n) for p, n in session.edits}
    m.dt = 0.5  # set behind the session's back (a script)
    session.play()
    assert not session.playing and "too long" in session.error
    assert not session.step(3) and m.step_count == 0


def one_body_with(relation: str) -> tuple[zora.Model, float]:
    """A free 2 kg particle (and a fixed one) under one relation; the omega^2 (1/s^2)
    it should report."""
    m = zora.Model(dt=1e-3)
    p = m.add(zora.Particle(position=(0.5, 0.2, 0.0), mass=2.0))
    anchor = m.add(zora.Particle(position=(0.0, 0.0, -1.0), fixed=True))
    if relation == "line repeller":
        from zora.physics.repellers import LineRepeller

        m.add(LineRepeller(p, points=[[0, 0], [1, 0]], starts=[0], stiffness=300.0))
        return m, 300.0 / 2
    if relation == "axis spring":
        from zora.physics.alignment import AxisSpring

        m.add(AxisSpring(anchor, p, stiffness=5.0, limit_stiffness=95.0))
        return m, 100.0 / 2  # beyond the tilt both pull
    strength = {"repelling magnet": -4.0, "attracting magnet": 4.0}[relation]
    m.add(zora.Magnet(anchor, p, strength=strength))
    d = math.dist((0.5, 0.2, 0.0), (0.0, 0.0, -1.0))
    return m, (2 * 4.0 / d ** 3 / 2 if strength < 0 else 0.0)


@pytest.mark.parametrize("relation", ["line repeller", "axis spring", "repelling magnet",
                                      "attracting magnet"])
def test_each_relation_reports_its_stiffness(relation):
    m, rate = one_body_with(relation)
    limit = m.step_limits().unstable_above
    if rate == 0.0:  # an attracting magnet pushes back less the closer: no limit
        assert limit is None
    else:
        assert limit.rate == pytest.approx(rate)
        assert limit.seconds == pytest.approx(2 / math.sqrt(rate), rel=1e-8)


def test_info_prints_the_bounds(capsys):
    import json

    assert main(["info", "hanging-net", "--json"]) == 0
    step = json.loads(capsys.readouterr().out)["time_step"]
    assert step["substep"] == 0.005
    assert step["substep"] < step["stable_below"] < step["unstable_above"]
    assert "hanging-net/edges" in step["unstable_above_by"]
