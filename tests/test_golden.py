"""Golden states: the shipped models, run a fixed number of steps, give the same bits as
when the digests below were recorded. A change to the engine's internals (storage, step
pipeline, kernels) must keep them; a change that means to alter results updates them, and
says so in its commit. The digest covers the whole saved state (every property, every
array, the clock and the random generator), not the ids' numbering or the version.

Floating-point results may differ between builds of numpy and numba, so the digests are
checked with the versions they were recorded with and skipped, saying why, with others.
They must not depend on the CPU: no result may go through BLAS, whose kernels are chosen
per CPU and round differently (the QuadMesher's rules did, and its digest changed from one
machine to the next); a run with another OpenBLAS kernel set gives the same bits.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import numba
import numpy as np
import pytest
from lxml import etree

from zora.apps.catalog import build_model
from zora.io.writer import to_xml

RECORDED_WITH = {"numpy": "2.4.6", "numba": "0.68.1"}
GOLDEN = {
    # model: (steps, digest of the state after them)
    "hanging-net": (400, "5636da483831f223"),
    # re-recorded when the fold barrier and field_reach came in: their properties are in
    # the state (the positions after 700 steps are the bits of before); and when the
    # field's pull came to grow with the sphere (a change of behaviour); and when the
    # growth by strips from a cube became the default (a change of behaviour; with
    # growth="nodes" the positions and velocities after 700 steps are the bits of before);
    # and when split_beside_chains came in (a property in the state: the positions and
    # velocities after 700 steps are the bits of before); and when parity_stops came in
    # (a property in the state; the planes are not on yet at 700 steps, the positions
    # are the bits of before); and when split_stop came in (the same); and when
    # floor_rows came in (the same), and anchor_after (the same), and split_undo_time
    # (the same); and when the edges and diagonals became stiffer, 80 and 35 N/m (a
    # change of behaviour); and when split_against_mesh came in (a property in the state;
    # the positions after 700 steps are the bits of before), and strips_to_mean_edge
    # (off; the same), and when it became the default (the sphere is not at full size
    # at 700 steps: the positions are the bits of before), and strips_by_lines (the
    # same); and when rest_edge_ratio and rest_edge came in (two properties in the state;
    # without them the state after 700 steps gives 1f8c7020183e6127, the digest before);
    # and when step_riser_angle came in and step_reach became 3 (without the one and with
    # 1.5 the state after 700 steps gives e9cf05cf5b641059, the digest before); and
    # when placed_turn came in (a property in the state, 0 for the built-in: without it
    # the state after 700 steps gives 1ea365151e0baae6, the digest before)
    "quadmesher": (700, "8031223facdad76a"),
    # past the first calm, so the thinning out is in it; re-recorded when the rules
    # became hard limits (LineRepeller clearances) and the mending came in, and when the
    # line pushes lost their step at obtuse corners, and thin_loss became 9 m^2; and when
    # mend_share became 0.1 (a property in the state: with 0.05 set back, the old digest);
    # and when the pull to the cells became a force that goes on after the thinning, with
    # cell_pull 4, and a move off a hard limit back over another went where the two meet;
    # and when the trials after the thinning came in (off by default: their properties
    # are in the state, the positions and velocities after 1500 steps are the old bits);
    # and when a hard limit came to take the speed against a body's whole move (a change
    # of behaviour), with carried_forest in the state and the trials on by default
    # (they begin later: the positions after 1500 steps are the bits of trials off); and
    # when slab no column can carry without pressing into the push off a path stopped
    # being any column's load (20 of the built-in plan's 32,785 samples; with them
    # counted again, 1f6ffa1d4382f8db, the digest before); and when a column came to
    # shrink no smaller than its circle reaches the slab only it carries (a change of
    # behaviour, with sole_reach in the state)
    "twister": (1500, "d5764a42e322588d"),
}


def state_digest(model) -> str:
    """sha256 (16 hex digits) of the model's saved state, without the generator's version."""
    root = to_xml(model).getroot()
    root.attrib.pop("generator", None)
    return hashlib.sha256(etree.tostring(root)).hexdigest()[:16]


@pytest.mark.parametrize("name", list(GOLDEN))
def test_shipped_models_give_the_recorded_bits(name):
    have = {"numpy": np.__version__, "numba": numba.__version__}
    if have != RECORDED_WITH:
        pytest.skip(f"digests recorded with {RECORDED_WITH}, this is {have}")
    steps, digest = GOLDEN[name]
    _, model = build_model(name)
    model.run(steps)
    assert state_digest(model) == digest


def test_the_bits_do_not_depend_on_the_blas_kernels():
    """The QuadMesher's golden run with OpenBLAS's generic x86 kernels (as another CPU
    would pick others) gives the digest it gives here."""
    steps, _ = GOLDEN["quadmesher"]
    _, model = build_model("quadmesher")
    model.run(steps)
    here = state_digest(model)
    script = ("import sys; sys.path.insert(0, sys.argv[1]); from test_golden import "
              "state_digest; from zora.apps.catalog import build_model; "
              f"_, m = build_model('quadmesher'); m.run({steps}); print(state_digest(m))")
    env = {**os.environ, "OPENBLAS_CORETYPE": "Prescott"}
    other = subprocess.run([sys.executable, "-c", script, os.path.dirname(__file__)],
                           env=env, capture_output=True, text=True, check=True, timeout=900)
    assert other.stdout.strip() == here


RIGID = """
import sys
sys.path.insert(0, sys.argv[1])
import zora
from test_golden import state_digest
m = zora.Model(dt=2e-3, seed=1)
a = m.add(zora.Block(position=(0, 0, 0), size=(1, 2, 3), mass=2.0,
                     angular_velocity=(0.3, 1.0, -0.4), name="a"))
b = m.add(zora.Block(position=(2.5, 0.3, 0.2), size=(0.5, 1, 1), mass=1.0, name="b"))
m.add(zora.Spring(a, b, stiffness=40.0, damping=0.2, rest_length=1.0,
                  anchor_a=(0.5, 1.0, 0.2), anchor_b=(-0.25, 0.1, 0.5)))
m.add(zora.Gravity(b, acceleration=(0, 0, -9.81)))
m.run(600)
print(state_digest(m))
"""


def test_rigid_bodies_give_the_same_bits_with_other_blas_kernels():
    """Turning anchors with the bodies' rotations sums 3 x 3 products in a fixed order
    (numba's ``@`` would call BLAS): the run gives the same bits under OpenBLAS's generic
    kernels as here."""
    here_dir = os.path.dirname(__file__)
    runs = [subprocess.run([sys.executable, "-c", RIGID, here_dir], env=env,
                           capture_output=True, text=True, check=True, timeout=900)
            for env in (dict(os.environ), {**os.environ, "OPENBLAS_CORETYPE": "Prescott"})]
    assert runs[0].stdout.strip() and runs[0].stdout == runs[1].stdout
