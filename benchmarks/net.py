"""Benchmark: the hanging net at 300 x 300 particles (179,400 springs).

Two corners fixed, gravity, drag 0.1, stiffness 100, damping 0.5, semi-implicit Euler,
dt 1e-3. Prints steady-state steps per second and million spring updates per second for
zora and, in the same run, for a plain-numpy implementation of the same step (positions as
a (3, N) array, np.bincount scatter), and the ratio.

    python benchmarks/net.py [--size 300] [--seconds 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from zora.apps.examples.hanging_net import grid, hanging_net


class NumpyNet:
    """The same net stepped with plain numpy: the baseline."""

    def __init__(self, n: int, spacing: float = 1.0) -> None:
        positions, pairs = grid(n, n, spacing)
        self.x = np.ascontiguousarray(positions.T)  # (3, N)
        self.v = np.zeros_like(self.x)
        self.i, self.j = pairs[:, 0], pairs[:, 1]
        self.rest = spacing
        self.k, self.c, self.drag, self.dt = 100.0, 0.5, 0.1, 1e-3
        self.free = np.ones(n * n, dtype=bool)
        self.free[[0, n * n - 1]] = False
        self.n = n * n

    def step(self) -> None:
        x, v, i, j = self.x, self.v, self.i, self.j
        d = x[:, j] - x[:, i]
        length = np.sqrt((d * d).sum(axis=0))
        u = d / length
        vrel = ((v[:, j] - v[:, i]) * u).sum(axis=0)
        mag = self.k * (length - self.rest) + self.c * vrel
        f = np.empty_like(x)
        for axis in range(3):
            fa = mag * u[axis]
            f[axis] = np.bincount(i, fa, self.n) - np.bincount(j, fa, self.n)
        f -= self.drag * v
        f[2] -= 9.81
        v += f * self.dt * self.free
        x += v * self.dt


def measure(step, seconds: float, warmup: int = 20) -> float:
    for _ in range(warmup):
        step()
    count = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        step()
        count += 1
    return count / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=300)
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    n = args.size
    springs = 2 * n * (n - 1)
    model = hanging_net(rows=n, cols=n, spacing=1.0, stiffness=100.0, damping=0.5, drag=0.1,
                        corners=2, dt=1e-3)
    zora_sps = measure(model.step, args.seconds)
    base = NumpyNet(n)
    base_sps = measure(base.step, args.seconds)
    print(f"hanging net {n}x{n}: {n * n} particles, {springs} springs")
    print(f"zora : {zora_sps:8.1f} steps/s  {zora_sps * springs / 1e6:8.1f} M spring updates/s")
    print(f"numpy: {base_sps:8.1f} steps/s  {base_sps * springs / 1e6:8.1f} M spring updates/s")
    print(f"ratio: {zora_sps / base_sps:.2f}x the numpy baseline")


if __name__ == "__main__":
    main()
