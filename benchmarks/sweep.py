"""Benchmark: a 16-variant sweep of the QuadMesher with 1 and with 2 workers.

Prints the wall time of each, the speed-up of 2 workers over 1, and the overhead per run
against the baseline from the same run: the same variants run one after another in one
process as a plain ``zora run`` does (build, run until stable, save), without the sweep.

    python benchmarks/sweep.py [--variants 16]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from zora.apps.catalog import build_model
from zora.io import save
from zora.sweep import LocalPool, Sweep, parse_vary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", type=int, default=16)
    args = parser.parse_args()
    half = max(1, args.variants // 4)
    axes = [parse_vary(f"edge_length=0.38:0.46:{half}"),
            parse_vary(f"mesher.split_ratio=1.1:1.2:{max(1, args.variants // half)}")]
    with tempfile.TemporaryDirectory() as tmp:
        sweep = Sweep("quadmesher", axes, Path(tmp) / "plain", max_steps=6000)
        variants = sweep.variants()
        start = time.perf_counter()
        for v in variants:
            _, model = build_model("quadmesher", {k: repr(x) for k, x in v.params.items()})
            model.run(until_stable=True, max_steps=6000)
            save(model, Path(tmp) / f"{v.id}.xml")
        plain = time.perf_counter() - start
        walls = {}
        for workers in (1, 2):
            s = Sweep("quadmesher", axes, Path(tmp) / f"w{workers}", max_steps=6000)
            start = time.perf_counter()
            records = s.run(LocalPool(workers))
            walls[workers] = time.perf_counter() - start
            assert all(r["status"] == "done" for r in records.values()), records
    n = len(variants)
    print(f"{n} QuadMesher variants")
    print(f"plain runs in one process: {plain:6.1f} s ({plain / n:.2f} s per run)")
    print(f"sweep, 1 worker          : {walls[1]:6.1f} s ({walls[1] / n:.2f} s per run, "
          f"overhead {100 * (walls[1] / plain - 1):+.0f} %: preview, OBJ, records, "
          f"worker start)")
    print(f"sweep, 2 workers         : {walls[2]:6.1f} s, speed-up {walls[1] / walls[2]:.2f}x")


if __name__ == "__main__":
    main()
