"""Benchmark: memory over long runs with topology edits.

Two runs: the QuadMesher pavilion for 20,000 steps (it splits, joins and turns edges, and
rebuilds its springs after each edit), and 10,000 add/remove cycles on a 20 x 20 net (a
particle and a spring added, then removed). For each it prints, every few thousand steps,
the rows alive in the body and spring tables, the id slots the tables hold (what their
id maps cost), the ratio of the two (the baseline is 1.0: a map exactly the size of what
is alive) and the process's resident memory. Memory is flat when the slots stop growing
once the live count does.

    python benchmarks/memory.py [--steps 20000] [--cycles 10000]
"""

from __future__ import annotations

import argparse
import resource

import numpy as np

import zora
from zora.apps.examples.hanging_net import hanging_net
from zora.apps.quadmesher import quadmesher


def rss_mb() -> float:
    """Peak resident memory of this process so far (MB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def line(label: str, model: zora.Model) -> str:
    bodies = model.world.bodies
    springs = model.world.tables[zora.Spring]
    return (f"{label:>14}: bodies {bodies.n:6d} alive / {bodies.slots:6d} slots "
            f"({bodies.slots / max(bodies.n, 1):4.2f}x), springs {springs.n:6d} / "
            f"{springs.slots:6d} ({springs.slots / max(springs.n, 1):4.2f}x), "
            f"peak RSS {rss_mb():6.0f} MB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--cycles", type=int, default=10_000)
    args = parser.parse_args()
    model = quadmesher()
    mesher = model.find("mesher")
    edits = 0
    last = mesher.last_edit
    for step in range(1, args.steps + 1):
        model.step()
        if mesher.last_edit != last:
            edits, last = edits + 1, mesher.last_edit
        if step % 5000 == 0 or step == args.steps:
            print(line(f"quadmesher {step}", model) + f", {edits} edit passes")
    net = hanging_net(rows=20, cols=20)
    nodes, edges = net.find("net"), net.find("edges")
    net.step()
    print(line("net start", net))
    for cycle in range(1, args.cycles + 1):
        new = nodes.append(np.array([[0.5, 0.5, -1.0]]))
        edges.connect([[int(new[0]), cycle % len(nodes)]])
        net.step()
        nodes.remove_rows(new)
        if cycle % 2500 == 0:
            print(line(f"net {cycle}", net))


if __name__ == "__main__":
    main()
