"""Benchmark: the QuadMesher pavilion to its stable state at several edge lengths.

For each edge length (default 0.4, 0.2, 0.1 and 0.07 m) it prints the quads, the time to
settle and the steps per second with the rules; the baseline, from the same run, is the
same settled model stepped with its agent's rules switched off (physics only), so the
ratio is what the shape grammar and growth rules cost. The cost per step per quad shows
whether the step grows linearly with the mesh.

    python benchmarks/quadmesher.py [--edges 0.4,0.2,0.1,0.07] [--max-steps 60000]
"""

from __future__ import annotations

import argparse
import time

from zora.apps.quadmesher import quadmesher
from zora.core.errors import ModelDegenerate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--edges", default="0.4,0.2,0.1,0.07",
                        help="edge lengths (m), comma-separated")
    parser.add_argument("--max-steps", type=int, default=60_000)
    args = parser.parse_args()
    for edge in (float(e) for e in args.edges.split(",")):
        model = quadmesher(edge_length=edge)
        start = time.perf_counter()
        try:
            result = model.run(until_stable=True, max_steps=args.max_steps)
        except ModelDegenerate as exc:
            print(f"edge {edge:4.2f} m: degenerate: {exc}")
            continue
        wall = time.perf_counter() - start
        m = model.metrics()
        mesher = model.find("mesher")
        rules = type(mesher).update
        type(mesher).update = lambda self, dt: None  # physics only, same state
        try:
            physics = model.run(steps=300).steps_per_second
        finally:
            type(mesher).update = rules
        rate = result.steps / wall
        per_quad = 1e6 / rate / max(m["faces"], 1)
        print(f"edge {edge:4.2f} m: {m['faces']:6d} quads, settled={result.stable} after "
              f"{result.steps} steps in {wall:6.1f} s ({rate:5.0f} steps/s, physics only "
              f"{physics:5.0f} steps/s, ratio {rate / physics:.2f}; {per_quad:5.1f} us per "
              f"step per quad); edge cv {m['edge_length_cv']:.3f}, angle dev "
              f"{m['angle_deviation_mean_deg']:.2f} deg", flush=True)


if __name__ == "__main__":
    main()
