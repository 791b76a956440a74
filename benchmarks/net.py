"""Benchmark: the hanging net at 300 x 300 particles (179,400 springs).

Two corners fixed, gravity, drag 0.1, stiffness 100, damping 0.5, semi-implicit Euler,
dt 1e-3, float64. Prints steady-state steps per second for zora and, in the same run,
for three baselines of the same step, and zora's ratio to each:

* numpy: positions as (N, 3), the per-spring forces summed with ``np.bincount`` (the
  plain version a good engineer writes first);
* scipy.sparse: the same with the spring-body incidence matrix (one sparse product for
  the extensions, one for the sums), the strongest plain-Python baseline;
* taichi (when installed: ``pip install zora-toolbox[bench]``): a CPU kernel per body that
  gathers its springs over a CSR adjacency, as taichi's own examples write a mass-spring
  step; the strongest peer we could install;
* grid bound: numba kernels that know the net is a grid (positions as three arrays, each
  spring found by a fixed index offset, no index arrays, forces summed by a stencil, so
  the loops vectorise). Not a general engine: a bound on what this machine gives for this
  step, beside which zora's and taichi's figures can be read.

Each runs ``--repeats`` times for ``--seconds``, interleaved, and the median counts.
With ``--busy`` a third process spins on one core the whole time, as a browser beside the
GUI does: zora chooses its own thread count (``Model.threads`` = 0, the default), and the
last line shows its speed against the same model held to one thread.

    python benchmarks/net.py [--size 300] [--seconds 3] [--repeats 3] [--busy]
"""

import argparse
import multiprocessing
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
from numba import njit, prange

from zora.apps.examples.hanging_net import grid, hanging_net

K, C, DRAG, DT, G = 100.0, 0.5, 0.1, 1e-3, 9.81


class NumpyNet:
    """The net stepped with plain numpy: per-spring forces, np.bincount sums."""

    def __init__(self, n: int) -> None:
        positions, pairs = grid(n, n, 1.0)
        self.x, self.v = positions.copy(), np.zeros_like(positions)
        self.i, self.j = pairs[:, 0], pairs[:, 1]
        self.free = np.ones((n * n, 1))
        self.free[[0, n * n - 1]] = 0.0
        self.n = n * n

    def step(self) -> None:
        x, v, i, j = self.x, self.v, self.i, self.j
        d = x[j] - x[i]
        length = np.sqrt(np.einsum("ij,ij->i", d, d))
        vrel = np.einsum("ij,ij->i", v[j] - v[i], d) / length
        f_s = ((K * (length - 1.0) + C * vrel) / length)[:, None] * d
        f = np.empty_like(x)
        for axis in range(3):
            f[:, axis] = (np.bincount(i, f_s[:, axis], self.n)
                          - np.bincount(j, f_s[:, axis], self.n))
        f -= DRAG * v
        f[:, 2] -= G
        v += f * DT * self.free
        x += v * DT


class SparseNet(NumpyNet):
    """The same step with the incidence matrix B (B x = x_j - x_i; forces -B^T f_s)."""

    def __init__(self, n: int) -> None:
        super().__init__(n)
        m = len(self.i)
        rows = np.repeat(np.arange(m), 2)
        cols = np.stack([self.i, self.j], axis=1).ravel()
        vals = np.tile([-1.0, 1.0], m)
        self.B = sp.csr_matrix((vals, (rows, cols)), shape=(m, self.n))
        self.BT = self.B.T.tocsr()

    def step(self) -> None:
        x, v = self.x, self.v
        d = self.B @ x
        length = np.sqrt(np.einsum("ij,ij->i", d, d))
        vrel = np.einsum("ij,ij->i", self.B @ v, d) / length
        f = -(self.BT @ (((K * (length - 1.0) + C * vrel) / length)[:, None] * d))
        f -= DRAG * v
        f[:, 2] -= G
        v += f * DT * self.free
        x += v * DT


@njit(parallel=True, error_model="numpy", cache=True)
def _offset_springs(x, y, z, u, v, w, offset, fx, fy, fz):  # pragma: no cover
    """f[t] = force of the spring from body t to body t + offset on body t, every t."""
    count = x.shape[0] - offset
    for block in prange((count + 2047) // 2048):
        for t in range(block * 2048, min(count, block * 2048 + 2048)):
            dx, dy, dz = x[t + offset] - x[t], y[t + offset] - y[t], z[t + offset] - z[t]
            length = np.sqrt(dx * dx + dy * dy + dz * dz)
            inv = 1.0 / length
            vrel = ((u[t + offset] - u[t]) * dx + (v[t + offset] - v[t]) * dy
                    + (w[t + offset] - w[t]) * dz) * inv
            mag = (K * (length - 1.0) + C * vrel) * inv
            fx[t], fy[t], fz[t] = mag * dx, mag * dy, mag * dz


@njit(parallel=True, error_model="numpy", cache=True)
def _grid_euler(n, x, y, z, u, v, w, h, vert, xo, yo, zo, uo, vo, wo):  # pragma: no cover
    """Semi-implicit Euler with the forces of the row springs h and column springs vert."""
    for r in prange(n):
        for col in range(n):
            i = r * n + col
            fx, fy, fz = -DRAG * u[i], -DRAG * v[i], -G - DRAG * w[i]
            if col < n - 1:
                fx, fy, fz = fx + h[0, i], fy + h[1, i], fz + h[2, i]
            if col > 0:
                fx, fy, fz = fx - h[0, i - 1], fy - h[1, i - 1], fz - h[2, i - 1]
            if r < n - 1:
                fx, fy, fz = fx + vert[0, i], fy + vert[1, i], fz + vert[2, i]
            if r > 0:
                fx, fy, fz = fx - vert[0, i - n], fy - vert[1, i - n], fz - vert[2, i - n]
            if i == 0 or i == n * n - 1:
                fx = fy = fz = 0.0
            uo[i], vo[i], wo[i] = u[i] + fx * DT, v[i] + fy * DT, w[i] + fz * DT
            xo[i], yo[i], zo[i] = x[i] + uo[i] * DT, y[i] + vo[i] * DT, z[i] + wo[i] * DT


class GridNet:
    """The same step by kernels that know the net is a grid (the bound; see module)."""

    def __init__(self, n: int) -> None:
        positions, _ = grid(n, n, 1.0)
        self.n = n
        self.state = np.zeros((2, 6, n * n))
        self.state[0, :3] = positions.T
        self.h = np.zeros((3, n * n))
        self.vert = np.zeros((3, n * n))

    def step(self) -> None:
        now, new = self.state
        # the row springs at offset 1 include each row's last body to the next row's
        # first, whose force the stencil never reads: a few extra, as a bound may
        _offset_springs(*now, 1, *self.h)
        _offset_springs(*now, self.n, *self.vert)
        _grid_euler(self.n, *now, self.h, self.vert, *new)
        self.state = self.state[::-1]


def taichi_net(n: int) -> Callable[[], None] | None:
    """A taichi CPU step (gather per body over a CSR), or None if taichi is missing."""
    try:
        import taichi as ti
    except ImportError:
        return None
    ti.init(arch=ti.cpu, default_fp=ti.f64, log_level=ti.WARN)
    positions, pairs = grid(n, n, 1.0)
    count = n * n
    src = np.concatenate([pairs[:, 0], pairs[:, 1]])
    dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.argsort(src, kind="stable")
    indptr = np.zeros(count + 1, dtype=np.int32)
    np.cumsum(np.bincount(src, minlength=count), out=indptr[1:])
    x = ti.Vector.field(3, ti.f64, count)
    v = ti.Vector.field(3, ti.f64, count)
    x2 = ti.Vector.field(3, ti.f64, count)
    v2 = ti.Vector.field(3, ti.f64, count)
    ptr = ti.field(ti.i32, count + 1)
    nbr = ti.field(ti.i32, len(dst))
    free = ti.field(ti.f64, count)
    x.from_numpy(positions)
    v.from_numpy(np.zeros_like(positions))
    ptr.from_numpy(indptr)
    nbr.from_numpy(dst[order].astype(np.int32))
    f_np = np.ones(count)
    f_np[[0, count - 1]] = 0.0
    free.from_numpy(f_np)

    @ti.kernel
    def step(x: ti.template(), v: ti.template(), xo: ti.template(), vo: ti.template()):
        for i in range(count):
            f = ti.Vector([0.0, 0.0, -G]) - DRAG * v[i]
            for e in range(ptr[i], ptr[i + 1]):
                j = nbr[e]
                d = x[j] - x[i]
                length = d.norm()
                vrel = (v[j] - v[i]).dot(d) / length
                f += (K * (length - 1.0) + C * vrel) / length * d
            nv = v[i] + f * DT * free[i]
            vo[i] = nv
            xo[i] = x[i] + nv * DT

    state = [x, v, x2, v2]

    def run() -> None:
        a, b, c, d = state
        step(a, b, c, d)
        state[:] = [c, d, a, b]

    def synced() -> None:
        run()
        ti.sync()

    return synced


def measure(step: Callable[[], None], seconds: float, warmup: int = 20) -> float:
    for _ in range(warmup):
        step()
    count = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        step()
        count += 1
    return count / (time.perf_counter() - start)


def spin(stop: Any) -> None:  # pragma: no cover
    """Keep one core busy until ``stop`` is set."""
    x = 0
    while not stop.is_set():
        for _ in range(100_000):
            x += 1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=300)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--busy", action="store_true",
                        help="keep one core busy with another process meanwhile")
    args = parser.parse_args()
    n = args.size
    springs = 2 * n * (n - 1)
    model = hanging_net(rows=n, cols=n, spacing=1.0, stiffness=K, damping=C, drag=DRAG,
                        corners=2, dt=DT)
    single = hanging_net(rows=n, cols=n, spacing=1.0, stiffness=K, damping=C, drag=DRAG,
                         corners=2, dt=DT)
    single.threads = 1
    runs: dict[str, Callable[[], None]] = {"zora": model.step, "zora 1 thread": single.step,
                                           "numpy": NumpyNet(n).step,
                                           "scipy.sparse": SparseNet(n).step}
    taichi = taichi_net(n)
    if taichi is not None:
        runs["taichi"] = taichi
    runs["grid bound"] = GridNet(n).step
    stop = multiprocessing.Event()
    busy = multiprocessing.Process(target=spin, args=(stop,), daemon=True)
    if args.busy:
        busy.start()
    try:
        speeds: dict[str, list[float]] = {name: [] for name in runs}
        for _ in range(args.repeats):
            for name, step in runs.items():
                speeds[name].append(measure(step, args.seconds))
    finally:
        stop.set()
        if args.busy:
            busy.join()
    median = {name: statistics.median(s) for name, s in speeds.items()}
    print(f"hanging net {n}x{n}: {n * n} particles, {springs} springs"
          + (", one core busy" if args.busy else ""))
    for name, sps in median.items():
        spread = f"{min(speeds[name]):.0f}-{max(speeds[name]):.0f}"
        print(f"{name:>13}: {sps:8.1f} steps/s ({spread})  "
              f"{sps * springs / 1e6:7.1f} M spring updates/s")
    for name in median:
        if name not in ("zora", "zora 1 thread"):
            print(f"ratio: zora / {name} = {median['zora'] / median[name]:.2f}x")
    if taichi is not None:
        print(f"ratio: taichi / grid bound = {median['taichi'] / median['grid bound']:.2f}x")
    print(f"zora kept {median['zora'] / median['zora 1 thread']:.2f}x of its single-thread "
          f"speed" + (" with one core busy" if args.busy else ""))
    if taichi is None:
        print("taichi is not installed (pip install zora-toolbox[bench]): no peer measured")


if __name__ == "__main__":
    main()
