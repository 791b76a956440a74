"""Benchmark: result quality on a fixed set of scenes and habitats, so a regression shows.

QuadMesher: the built-in pavilion, the shipped lantern and ``--scenes`` scenes generated
from a fixed seed (sphere radius 2-3 m, up to 3-6 openings whose sides are all at least
two edge lengths, an edge length apart or more and an edge length or more above the
floor line, the kind the targets are for; edges 0.35-0.5 m), each run to its
stable state. Per scene: closed and all quads, Euler characteristic, faces, mean edge
against the target, edge-length CV, mean corner-angle deviation from 90 degrees, the
share of the floor line and of the worst opening side that mesh edges follow, the
frames' worst corner (degrees off square: a board meeting the next nearly straight is a
fabrication problem the mean hides), seconds to settle; then the spread over the scenes.
``--place-corners`` says where the starts' valence-3 nodes go (``quadmesher(place_corners=
...)``: auto, the default, always or off). The targets (issue 15) are printed with it:
CV <= 0.12, angle deviation <= 5.9 deg, mean edge within 5 %, 100 % followed.

"Gaps off" counts the gaps between two openings or above the floor that no whole number
of quads fits to within 20 % (``Scene.misfits``): over 184 runs of the documented
kind, those without such a gap met every target in 98 %, those with one in 50 % (80
held-out runs: 91 % and 71 %).

Twister: the built-in plan, the shipped courtyard habitat and ``--habitats`` habitats
generated from the same seed (an L- or plain rectangle of 40-90 x 30-50 m, 0-2 openings,
1-2 paths across, 0-1 joint), each to its stable state, two at a time: columns, share of
the slab carried, rule violations, columns per covering bound (the fewest circles of the
largest bearing radius that can cover the area; target <= 1.2), then the spread.

With ``--peers`` each scene's sphere is also remeshed by Instant Meshes and by QuadriFlow
(``peers.py``, field-aligned remeshers, which follow no feature line), and the
QuadMesher's CV and angle are printed as ratios to each one's, the median over the
scenes.

    python benchmarks/quality.py [--scenes 6] [--habitats 4] [--seed 1] [--trials N]
                                 [--growth strips|nodes] [--peers]
                                 [--only quadmesher|twister]
                                 [--place-corners auto|always|off]
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import json
import multiprocessing
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from zora.apps.catalog import build_model
from zora.apps.quadmesher import quadmesher
from zora.apps.quadmesher.scene import from_dict, windows_spec
from zora.apps.quadmesher.startturn import PLACE_CORNERS
from zora.apps.twister.habitat import HabitatError
from zora.apps.twister.habitat import from_dict as habitat_from_dict
from zora.core.errors import ModelDegenerate

ROOT = Path(__file__).resolve().parent.parent


def generated_scenes(count: int, seed: int, folder: Path) -> list[Path]:
    """``count`` valid scene files with up to 3-6 openings (as many as fit in 200 tries)
    of the kind the targets are for (no scene note), from ``seed``."""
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
                scene = from_dict(spec([*openings, candidate]))
            except ValueError:
                continue
            if scene.kind_notes():  # the documented kind: every side two edge lengths,
                # the openings an edge length apart or more and above the floor line
                continue
            openings.append(candidate)
        path = folder / f"generated-{seed}-{len(out)}.json"
        path.write_text(json.dumps(spec(openings)))
        out.append(path)
    return out


def generated_habitats(count: int, seed: int, folder: Path) -> list[Path]:
    """``count`` valid habitat files (L-shaped or rectangular slabs with openings, paths
    and a joint), from ``seed``."""
    rng = np.random.default_rng(seed)
    out: list[Path] = []
    while len(out) < count:
        w, h = rng.uniform(40, 90), rng.uniform(30, 50)
        outline = [[0, 0], [w, 0], [w, h], [0, h]]
        if rng.random() < 0.6:  # an L: cut a corner off
            cw, ch = rng.uniform(0.3, 0.5) * w, rng.uniform(0.3, 0.5) * h
            outline = [[0, 0], [w, 0], [w, h - ch], [w - cw, h - ch], [w - cw, h], [0, h]]
        openings = []
        for _ in range(int(rng.integers(0, 3))):
            x, y, s = rng.uniform(8, w - 16), rng.uniform(8, h - 16), rng.uniform(4, 8)
            openings.append([[x, y], [x + s, y], [x + s, y + s], [x, y + s]])
        paths = []
        for _ in range(int(rng.integers(1, 3))):
            if rng.random() < 0.5:
                paths.append({"centreline": [[-5, rng.uniform(5, h - 5)],
                                             [w + 5, rng.uniform(5, h - 5)]],
                              "width": float(rng.uniform(2.5, 3.5))})
            else:
                paths.append({"centreline": [[rng.uniform(5, w - 5), -5],
                                             [rng.uniform(5, w - 5), h + 5]],
                              "width": float(rng.uniform(2.5, 3.5))})
        joints = []
        if rng.random() < 0.5:  # a joint from the lower edge to halfway up
            x = rng.uniform(0.3, 0.7) * w
            joints.append([[x, 0], [x, h * 0.5]])
        spec = {"slab": {"outline": outline, "height": float(rng.uniform(4, 6))},
                "openings": openings, "joints": joints, "paths": paths}
        try:
            habitat_from_dict(spec)
        except HabitatError:
            continue
        path = folder / f"habitat-{seed}-{len(out)}.json"
        path.write_text(json.dumps(spec))
        out.append(path)
    return out


def twister_row(job: tuple[str, str, int | None]) -> dict:
    """Run one habitat ('' for the built-in plan) to its stable state, with ``trials``
    trials after the thinning (``swarm.thin_trials``; None: the model's own); its figures."""
    name, habitat, trials = job
    _, model = build_model("twister", {"habitat": habitat} if habitat else None)
    if trials is not None:
        model.find("swarm").thin_trials = trials
    start = time.perf_counter()
    result = model.run(until_stable=True, max_steps=20_000)
    m = model.metrics()
    return {"name": name, "columns": m["columns"], "carried": m["carried_share"],
            "violations": m["violations"], "economy": m["economy"],
            "s": time.perf_counter() - start, "stable": result.stable,
            "met": all(t.met(m) for t in model.targets())}


def mesh_row(name: str, scene: str, growth: str = "strips", peers: bool = False,
             place_corners: str = "auto") -> dict | None:
    """Run one scene ('' for the built-in pavilion) to its stable state and print its
    figures; with ``peers`` also each peer's on the same sphere (``peers.PEERS``)."""
    model = quadmesher(scene=scene, growth=growth, place_corners=place_corners)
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
           "frame": m["frame_angle_deviation_max_deg"],
           "met": all(t.met(m) for t in model.targets()),
           # gaps no whole number of quads fits (Scene.misfits): what most misses share
           "misfits": m["misfit_gaps"]}
    ok = m["closed_manifold"] and m["all_quads"] and m["euler_characteristic"] == 2
    print(f"{name:>22}: {'closed quads' if ok else 'BROKEN MESH':12} {m['faces']:5d} faces  "
          f"edge {row['edge']:+6.1%}  CV {row['cv']:.3f}  angle {row['dev']:5.2f} deg  "
          f"floor {row['floor']:4.0%}  openings {row['opening']:4.0%}  "
          f"frames' worst corner {row['frame']:4.1f} deg  gaps off {row['misfits']}  "
          f"{row['s']:5.1f} s{'' if result.stable else '  NOT SETTLED'}")
    if peers:
        from peers import PEERS

        row["peers"] = {}
        for peer_name, remesh in PEERS.items():
            peer = row["peers"][peer_name] = remesh(model.find("mesher").scene(), target)
            print(f"{peer_name:>22}: {'closed quads' if peer['closed'] else 'BROKEN MESH':12} "
                  f"{peer['faces']:5d} faces  edge {peer['edge']:+6.1%}  "
                  f"CV {peer['cv']:.3f}  angle {peer['dev']:5.2f} deg  "
                  f"floor {peer['floor']:4.0%}  openings {peer['opening']:4.0%}  "
                  f"{peer['s']:5.1f} s")
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=6, help="generated scenes")
    parser.add_argument("--habitats", type=int, default=4, help="generated habitats")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--growth", default="strips", choices=("strips", "nodes"),
                        help="the QuadMesher's growth (mesher.growth; nodes: the paper's)")
    parser.add_argument("--peers", action="store_true",
                        help="also Instant Meshes and QuadriFlow on every scene's "
                             "sphere (peers.py; "
                             "pip install .[bench])")
    parser.add_argument("--place-corners", default="auto", choices=PLACE_CORNERS,
                        help="turn the starts so their valence-3 nodes lie away from "
                             "the openings: when one would land on an opening (auto), "
                             "always, or never (off) (quadmesher(place_corners=...))")
    parser.add_argument("--only", choices=("quadmesher", "twister"),
                        help="run one application's half of the table")
    parser.add_argument("--trials", type=int, default=None,
                        help="the Twister's trials after the thinning (swarm.thin_trials; "
                             "default: the model's own, 0: none)")
    args = parser.parse_args()
    if args.peers and not all(importlib.util.find_spec(m) for m in ("pynanoinstantmeshes",
                                                                     "pyQuadriFlow")):
        parser.error("--peers needs Instant Meshes and QuadriFlow: pip install .[bench]")
    # the kernels into numba's cache first, so no run's seconds include compiling them
    # (in a fresh checkout the first plan of each worker took 23 s instead of 12)
    spec = importlib.util.spec_from_file_location("compile_kernels",
                                                  ROOT / "scripts" / "compile_kernels.py")
    kernels = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(kernels)
    kernels.main()
    if args.only != "twister":
        quadmesher_table(args)
    if args.only != "quadmesher":
        twister_table(args)


def quadmesher_table(args: argparse.Namespace) -> None:
    """Every scene to its stable state, one row each, then the spread."""
    print(f"QuadMesher, growth by {args.growth} (targets: CV <= 0.12, angle <= 5.9 deg, "
          "edge within 5 %, 100 % followed)")
    with tempfile.TemporaryDirectory() as tmp:
        scenes = [("pavilion (built-in)", ""),
                  ("lantern", str(ROOT / "examples" / "scenes" / "lantern.json"))]
        scenes += [(p.stem, str(p)) for p in generated_scenes(args.scenes, args.seed,
                                                               Path(tmp))]
        rows = [r for r in (mesh_row(name, scene, args.growth, args.peers,
                                     args.place_corners)
                            for name, scene in scenes) if r]
    if rows:
        for key, label in (("cv", "edge CV"), ("dev", "angle deviation (deg)"),
                           ("frame", "frames' worst corner off square (deg)"),
                           ("s", "seconds to settle")):
            values = [r[key] for r in rows]
            print(f"{'spread':>22}: {label} {min(values):.3f}..{max(values):.3f} "
                  f"(median {statistics.median(values):.3f})")
        meets = sum(r["met"] for r in rows)  # the targets the mesher states
        fitting = [r for r in rows if not r["misfits"]]
        print(f"{'targets met':>22}: {meets} of {len(scenes)} scenes; "
              f"{sum(r['met'] for r in fitting)} of the {len(fitting)} without a gap that "
              f"no whole number of quads fits (gaps off 0)")
        if args.peers:
            print(f"{'lines followed':>22}: at least "
                  f"{min(min(r['floor'], r['opening']) for r in rows):.0%}; "
                  f"CV <= 0.12 and angle <= 5.9 deg in "
                  f"{sum(r['cv'] <= 0.12 and r['dev'] <= 5.9 for r in rows)} of {len(rows)}")
            for peer_name in rows[0]["peers"]:
                peer = [r["peers"][peer_name] for r in rows]
                ratios = {key: [r[key] / q[key] for r, q in zip(rows, peer, strict=True)]
                          for key in ("cv", "dev")}
                print(f"{peer_name:>22}: lines followed at most "
                      f"{max(max(q['floor'], q['opening']) for q in peer):.0%}; CV <= 0.12 "
                      f"and angle <= 5.9 deg in "
                      f"{sum(q['cv'] <= 0.12 and q['dev'] <= 5.9 for q in peer)} of "
                      f"{len(peer)}; QuadMesher / {peer_name}: " + ", ".join(
                          f"{label} x{statistics.median(v):.2f} median "
                          f"({min(v):.2f}..{max(v):.2f})" for label, v in
                          (("edge CV", ratios["cv"]), ("angle", ratios["dev"]))))


def twister_table(args: argparse.Namespace) -> None:
    """Every habitat to its stable state, two at a time, one row each, then the spread."""
    print("Twister (targets: >= 99 % carried, no violations, <= 1.2 x the covering bound)")
    with tempfile.TemporaryDirectory() as tmp:
        jobs = [("built-in plan", "", args.trials),
                ("courtyard", str(ROOT / "examples" / "habitats" / "courtyard.json"),
                 args.trials)]
        jobs += [(p.stem, str(p), args.trials)
                 for p in generated_habitats(args.habitats, args.seed, Path(tmp))]
        # one numba thread per worker: two workers of two threads each on two cores took
        # twice as long per plan (the built-in 24 s against 12 s alone)
        threads = os.environ.get("NUMBA_NUM_THREADS")
        os.environ["NUMBA_NUM_THREADS"] = "1"  # read by the workers as they start
        try:
            with multiprocessing.get_context("spawn").Pool(2) as pool:
                plans = pool.map(twister_row, jobs)
        finally:
            if threads is None:
                del os.environ["NUMBA_NUM_THREADS"]
            else:
                os.environ["NUMBA_NUM_THREADS"] = threads
    for r in plans:
        print(f"{r['name']:>22}: {r['columns']:4d} columns  carried {r['carried']:6.1%}  "
              f"violations {r['violations']}  {r['economy']:.2f} x the covering bound  "
              f"{r['s']:5.1f} s{'' if r['stable'] else '  NOT SETTLED'}"
              f"  targets {'met' if r['met'] else 'not met'}")
    for key, label in (("economy", "x the covering bound"), ("carried", "carried share"),
                       ("s", "seconds to settle")):
        values = [r[key] for r in plans]
        print(f"{'spread':>22}: {label} {min(values):.3f}..{max(values):.3f} "
              f"(median {statistics.median(values):.3f})")
    print(f"{'targets met':>22}: {sum(r['met'] for r in plans)} of {len(plans)} plans")


if __name__ == "__main__":
    main()
