"""Benchmark: save and load a 100,000-particle model (a 250 x 400 hanging net).

Prints zora's save and load times beside a plain baseline from the same run: the same
positions and velocities written and read with numpy's text I/O (np.savetxt /
np.loadtxt, round-trip %.17g format), as a ratio.

    python benchmarks/io.py
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

import zora
from zora.apps.examples.hanging_net import hanging_net


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def main() -> None:
    model = hanging_net(rows=250, cols=400)
    model.run(steps=10)
    net = model.find("net")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "net.xml"
        save_s = timed(lambda: zora.save(model, path))
        loaded = []
        load_s = timed(lambda: loaded.append(zora.load(path)))
        assert np.array_equal(loaded[0].find("net").positions, net.positions)
        size = path.stat().st_size
        txt = Path(tmp) / "net.txt"
        both = np.hstack([net.positions, net.velocities])
        base_save = timed(lambda: np.savetxt(txt, both, fmt="%.17g"))
        base_load = timed(lambda: np.loadtxt(txt))
    n = len(net)
    print(f"model: {n} particles, {len(model.find('edges'))} springs, file {size / 1e6:.1f} MB")
    print(f"save: zora {save_s:6.2f} s   numpy text {base_save:6.2f} s   "
          f"ratio {base_save / save_s:.2f}x")
    print(f"load: zora {load_s:6.2f} s   numpy text {base_load:6.2f} s   "
          f"ratio {base_load / load_s:.2f}x")


if __name__ == "__main__":
    main()
