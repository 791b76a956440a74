"""Benchmark: the Groningen Twister to its stable state.

Runs the built-in Stadsbalkon habitat and the same plan scaled to four times the area
(about 600 columns), printing the time to settle, steps per second and the result. The
baselines, from the same run, on the settled large swarm, as ratios: the tops' neighbour
repulsion done all-pairs (numpy, N^2) against the k-d tree the model uses; and the
sensing's k nearest tops of every slab sample (the model's bucket-grid kernel) against
scipy's k-d tree on every core, the strongest plain peer (the same answer: checked).

    python benchmarks/twister.py
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from zora.apps.twister import twister
from zora.apps.twister.habitat import stadsbalkon
from zora.apps.twister.nearest import k_nearest


def scaled_plan(factor: float) -> dict:
    plan = json.loads(stadsbalkon().to_json())
    plan["slab"]["outline"] = (np.array(plan["slab"]["outline"]) * factor).tolist()
    plan["openings"] = [(np.array(o) * factor).tolist() for o in plan["openings"]]
    plan["joints"] = [(np.array(j) * factor).tolist() for j in plan["joints"]]
    for p in plan["paths"]:
        p["centreline"] = (np.array(p["centreline"]) * factor).tolist()
    return plan


def settle(habitat: str) -> tuple:
    model = twister(habitat=habitat)
    start = time.perf_counter()
    result = model.run(until_stable=True, max_steps=40_000)
    wall = time.perf_counter() - start
    return model, result, wall


def all_pairs_push(p: np.ndarray, radius: np.ndarray, k: float, scale: float) -> np.ndarray:
    d = p[:, None, :] - p[None]
    dist = np.linalg.norm(d, axis=2)
    target = scale * (radius[:, None] + radius[None])
    push = np.where((dist < target) & (dist > 0), k * (target - dist), 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(dist[..., None] > 0, d / dist[..., None], 0.0)
    return (push[..., None] * unit).sum(axis=1)


def per_call(fn, repeats: int = 50) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        big = Path(tmp) / "big.json"
        big.write_text(json.dumps(scaled_plan(2.0)))
        for name, habitat in (("built-in", ""), ("4x area", str(big))):
            model, result, wall = settle(habitat)
            m = model.metrics()
            print(f"{name:9s}: {m['columns']:4d} columns, settled={result.stable} after "
                  f"{result.steps} steps in {wall:6.1f} s ({result.steps / wall:6.0f} steps/s); "
                  f"carried {m['carried_share']:.3f}, economy {m['economy']:.2f}, "
                  f"violations {m['violations']}")
    swarm = model.find("swarm")
    rows = model.world.bodies.rows(np.array([c.top.id for c in swarm.columns.members]))
    p = model.world.bodies.col("pos")[rows, :2]
    radius = model.world.bodies.col("radius")[rows]
    repeller = model.find("tops-apart")
    state = model.world.state()
    tree = per_call(lambda: repeller.add_forces(model.world, state))
    brute = per_call(lambda: all_pairs_push(p, radius, 10.0, np.sqrt(3) / 2))
    print(f"neighbour repulsion, {len(p)} tops: k-d tree {tree * 1e3:.2f} ms, all-pairs "
          f"{brute * 1e3:.2f} ms, ratio {brute / tree:.1f}x")
    samples = swarm.slab_samples()
    grid = per_call(lambda: k_nearest(samples, p, 8))
    kd = per_call(lambda: cKDTree(p).query(samples, k=8, workers=-1))
    same = np.array_equal(k_nearest(samples, p, 8)[1], cKDTree(p).query(samples, k=8)[1])
    print(f"sensing, {len(samples)} samples x 8 nearest of {len(p)} tops: bucket grid "
          f"{grid * 1e3:.2f} ms, scipy k-d tree {kd * 1e3:.2f} ms, ratio {kd / grid:.1f}x"
          f"{'' if same else '  DIFFERENT NEIGHBOURS'}")


if __name__ == "__main__":
    main()
