"""Benchmark: result quality on a fixed set of scenes and habitats, so a regression shows.

QuadMesher: the built-in pavilion, the shipped lantern and ``--scenes`` scenes generated
from a fixed seed (sphere radius 2-3 m, 3-6 openings, edges 0.35-0.5 m), each run to its
stable state. Per scene: closed and all quads, Euler characteristic, faces, mean edge
against the target, edge-length CV, mean corner-angle deviation from 90 degrees, the
share of the floor line and of the worst opening side that mesh edges follow, seconds
to settle; then the spread over the scenes. The targets (issue 15) are printed with it:
CV <= 0.12, angle deviation <= 5.9 deg, mean edge within 5 %, 100 % followed.

Twister: the built-in plan and the shipped courtyard habitat to their stable states:
columns, share of the slab carried, rule violations, columns per covering bound (the
fewest circles of the largest bearing radius that can cover the area; target <= 1.2).

    python benchmarks/quality.py [--scenes 6] [--seed 1]
"""

from __future__ import annotations

import argparse
import functools
import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from zora.apps.catalog import build_model
from zora.apps.quadmesher import quadmesher
from zora.apps.quadmesher.scene import from_dict, windows_spec
from zora.core.errors import ModelDegenerate

ROOT = Path(__file__).resolve().parent.parent


def generated_scenes(count: int, seed: int, folder: Path) -> list[Path]:
    """``count`` valid scene files with 3-6 openings, from ``seed``."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        radius = rng.uniform(2.0, 3.0)
        centre = np.array([0.0, 0.0, rng.uniform(0.3, 0.5) * radius])
        edge = rng.uniform(0.35, 0.5)
        wanted = int(rng.integers(3, 7))
        spec = functools.partial(windows_spec, radius, centre, edge)

        openings: list[tuple] = []
        for _ in range(200):
            if len(openings) == wanted:
                break
            candidate = (rng.uniform(-180, 180), rng.uniform(5, 35), rng.uniform(20, 40),
                         rng.uniform(18, 35))
            try:
                from_dict(spec([*openings, candidate]))
            except ValueError:
                continue
            openings.append(candidate)
        path = folder / f"generated-{seed}-{len(out)}.json"
        path.write_text(json.dumps(spec(openings)))
        out.append(path)
    return out


def mesh_row(name: str, scene: str) -> dict | None:
    model = quadmesher(scene=scene)
    start = time.perf_counter()
    try:
        result = model.run(until_stable=True, max_steps=20_000)
    except ModelDegenerate as exc:
        print(f"{name:>22}: degenerate: {exc}")
        return None
    m = model.metrics()
    target = model.find("mesher").edge_length
    row = {"cv": m["edge_length_cv"], "dev": m["angle_deviation_mean_deg"],
           "edge": m["edge_length_mean_m"] / target - 1.0, "floor": m["floor_alignment"],
           "opening": m["opening_alignment_min"], "s": time.perf_counter() - start,
           "met": all(t.met(m) for t in model.targets())}
    ok = m["closed_manifold"] and m["all_quads"] and m["euler_characteristic"] == 2
    print(f"{name:>22}: {'closed quads' if ok else 'BROKEN MESH':12} {m['faces']:5d} faces  "
          f"edge {row['edge']:+6.1%}  CV {row['cv']:.3f}  angle {row['dev']:5.2f} deg  "
          f"floor {row['floor']:4.0%}  openings {row['opening']:4.0%}  "
          f"{row['s']:5.1f} s{'' if result.stable else '  NOT SETTLED'}")
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=6, help="generated scenes")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    print("QuadMesher (targets: CV <= 0.12, angle <= 5.9 deg, edge within 5 %, 100 % followed)")
    with tempfile.TemporaryDirectory() as tmp:
        scenes = [("pavilion (built-in)", ""),
                  ("lantern", str(ROOT / "examples" / "scenes" / "lantern.json"))]
        scenes += [(p.stem, str(p)) for p in generated_scenes(args.scenes, args.seed,
                                                               Path(tmp))]
        rows = [r for r in (mesh_row(name, scene) for name, scene in scenes) if r]
    if rows:
        for key, label in (("cv", "edge CV"), ("dev", "angle deviation (deg)"),
                           ("s", "seconds to settle")):
            values = [r[key] for r in rows]
            print(f"{'spread':>22}: {label} {min(values):.3f}..{max(values):.3f} "
                  f"(median {statistics.median(values):.3f})")
        meets = sum(r["met"] for r in rows)  # the targets the mesher states
        print(f"{'targets met':>22}: {meets} of {len(scenes)} scenes")
    print("Twister (targets: >= 99 % carried, no violations, <= 1.2 x the covering bound)")
    for name, habitat in (("built-in plan", ""),
                          ("courtyard", str(ROOT / "examples" / "habitats" / "courtyard.json"))):
        _, model = build_model("twister", {"habitat": habitat} if habitat else None)
        start = time.perf_counter()
        result = model.run(until_stable=True, max_steps=20_000)
        m = model.metrics()
        met = all(t.met(m) for t in model.targets())
        print(f"{name:>22}: {m['columns']:4d} columns  carried {m['carried_share']:6.1%}  "
              f"violations {m['violations']}  {m['economy']:.2f} x the covering bound  "
              f"{time.perf_counter() - start:5.1f} s{'' if result.stable else '  NOT SETTLED'}"
              f"  targets {'met' if met else 'not met'}")


if __name__ == "__main__":
    main()
