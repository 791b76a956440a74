"""Compile the numba kernels once, into numba's cache, before the tests start.

In a fresh checkout every test worker, and every server or command a test starts before
the cache is written, compiles the kernels it uses again (about 26 s each on this
machine). ``./test.sh`` runs this while it checks for the browser, so the workers and
the processes they start load the kernels from the cache instead. It runs each shipped
model and a pair of rigid bodies (Block, Plane, Spring, Magnet, Gravity, ViscousDrag) a
few steps; a kernel it misses is compiled where it is first used, as before.
"""

from __future__ import annotations

import zora
from zora.apps.catalog import CATALOG, build_model


def main() -> None:
    for name in CATALOG:
        _, model = build_model(name)
        model.run(steps=30)
    m = zora.Model(dt=2e-3, seed=1)
    a = m.add(zora.Block(position=(0, 0, 0), size=(1, 2, 3), mass=2.0,
                         angular_velocity=(0.3, 1.0, -0.4), name="a"))
    b = m.add(zora.Block(position=(2.5, 0.3, 0.2), size=(0.5, 1, 1), mass=1.0, name="b"))
    m.add(zora.Plane(position=(0, 0, -3), name="ground"))
    m.add(zora.Spring(a, b, stiffness=40.0, damping=0.2, rest_length=1.0,
                      anchor_a=(0.5, 1.0, 0.2), anchor_b=(-0.25, 0.1, 0.5)))
    m.add(zora.Magnet(a, b, strength=1.0))
    m.add(zora.Gravity(b, acceleration=(0, 0, -9.81)))
    m.add(zora.ViscousDrag(a, coefficient=0.1))
    m.run(steps=30)


if __name__ == "__main__":
    main()
