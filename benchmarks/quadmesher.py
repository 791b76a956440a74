"""Benchmark: the QuadMesher pavilion to its stable state, at 0.4 m and at 0.15 m edges.

Prints the time to settle and steps per second; the baseline, from the same run, is the
same settled model stepped with its agent's rules switched off (physics only), so the
ratio is what the shape grammar and growth rules cost.

    python benchmarks/quadmesher.py [--fine-edge 0.15] [--max-steps 20000]
"""

from __future__ import annotations

import argparse
import time

from zora.apps.quadmesher import quadmesher


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fine-edge", type=float, default=0.15)
    parser.add_argument("--max-steps", type=int, default=20_000)
    args = parser.parse_args()
    for edge in (0.4, args.fine_edge):
        model = quadmesher(edge_length=edge)
        start = time.perf_counter()
        result = model.run(until_stable=True, max_steps=args.max_steps)
        wall = time.perf_counter() - start
        m = model.metrics()
        mesher = model.find("mesher")
        rules = type(mesher).update
        type(mesher).update = lambda self, dt: None  # physics only, same state
        try:
            physics = model.run(steps=500).steps_per_second
        finally:
            type(mesher).update = rules
        print(f"edge {edge:4.2f} m: {m['faces']:5d} quads, settled={result.stable} after "
              f"{result.steps} steps in {wall:6.1f} s ({result.steps / wall:5.0f} steps/s, "
              f"physics only {physics:5.0f} steps/s, ratio {result.steps / wall / physics:.2f}); "
              f"irregular {m['irregular_nodes']}, edge cv {m['edge_length_cv']:.3f}, "
              f"angle dev {m['angle_deviation_mean_deg']:.1f} deg")


if __name__ == "__main__":
    main()
