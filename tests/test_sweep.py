"""Sweeps: plans, the output folder, failures and resume, and the dask executor."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import matplotlib.image
import pytest

from zora.cli import main
from zora.sweep import LocalPool, Sweep, SweepError, parse_vary, plan
from zora.sweep.executors import DaskExecutor


def test_plans():
    axes = [parse_vary("rows=3,4"), parse_vary("stiffness=10:30:3")]
    grid = plan(axes)
    assert [v.params for v in grid][:2] == [{"rows": 3, "stiffness": 10.0},
                                            {"rows": 3, "stiffness": 20.0}]
    assert len(grid) == 6 and len({v.id for v in grid}) == 6
    lhs = plan(axes, samples=5, seed=3)
    assert lhs == plan(axes, samples=5, seed=3) and len(lhs) == 5
    assert all(10.0 <= v.params["stiffness"] <= 30.0 for v in lhs)
    # a Latin hypercube puts one sample in each fifth of every range
    strata = sorted(int((v.params["stiffness"] - 10) / 20 * 5) for v in lhs)
    assert strata == [0, 1, 2, 3, 4]
    for bad in ("rows", "rows=", "rows=1:2", "rows=a:b:3", "rows=1:2:0"):
        with pytest.raises(SweepError):
            plan([parse_vary(bad)])


def test_a_sweep_of_too_many_runs_is_refused_before_anything_is_built(tmp_path, capsys):
    """A count mistyped (1000000 for 10) or a grid of two long axes: refused at once, in
    one line naming the count, with nothing written; --max-runs raises the limit."""
    axes = [parse_vary("a=0:1:101"), parse_vary("b=0:1:100")]
    with pytest.raises(SweepError, match=r"^10,100 runs planned \(101 x 100\), more than "
                                         r"--max-runs 10,000"):
        plan(axes)
    assert len(plan(axes, max_runs=20_000)) == 10_100
    with pytest.raises(SweepError, match=r"^20,000 runs planned \(--samples 20,000\)"):
        plan(axes, samples=20_000)
    with pytest.raises(SweepError, match="1,000,000,000,000 values; at most 1,000,000"):
        parse_vary("a=0:1:1000000000000")
    out = tmp_path / "s"
    assert main(["sweep", "quadmesher", "--vary", "start_turn=0:10:1000000",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["zora: error: 1,000,000 runs planned, more than --max-runs 10,000: vary "
                   "fewer values, sample (--samples K), or raise --max-runs"]
    assert not out.exists()


def read_csv(path):
    with open(path) as f:
        return list(csv.reader(f))


def check_folder(out, n):
    rows = read_csv(out / "data.csv")  # what Design Explorer loads from a folder
    assert (out / "results.csv").read_text() == (out / "data.csv").read_text()
    assert len(rows) == 1 + n
    header = rows[0]
    assert header[-2:] == ["img", "threeD"]
    assert all(h.startswith(("in:", "out:")) for h in header[:-2])
    assert "out:steps" in header and "out:steps [s]" not in header  # a count: no unit
    steps = header.index("out:steps")
    for row in rows[1:]:
        if row[-1]:  # a finished run: relative paths to a PNG and a three.js scene
            assert not row[-2].startswith("/") and (out / row[-2]).exists()
            scene = json.loads((out / row[-1]).read_text())
            assert scene["metadata"]["type"] == "Object" and scene["object"]["children"]
            assert row[steps].isdigit()  # integers written as integers
    page = (out / "index.html").read_text()
    status = read_csv(out / "status.csv")[1:]
    for run_id, state, _, _ in status:
        assert run_id in page
        if state == "done":
            png = out / "runs" / run_id / "preview.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert matplotlib.image.imread(png).shape[2] in (3, 4)
            assert (out / "runs" / run_id / "state.xml").exists()
    assert "http://" not in page and "https://" not in page  # no network needed
    return rows, status


def test_sweep_of_the_net_with_a_failure_and_resume(tmp_path, capsys):
    out = tmp_path / "net"
    argv = ["sweep", "hanging-net", "--vary", "rows=3,4", "--vary", "dt=0.005,2.0",
            "--set", "cols=3", "--steps", "100", "--workers", "2", "--out", str(out),
            "--quiet"]
    assert main(argv) == 0
    rows, status = check_folder(out, 4)
    assert rows[0][:2] == ["in:rows", "in:dt"] and "out:kinetic_energy [J]" in rows[0]
    states = {r[0]: r[1] for r in status}
    assert sorted(states.values()) == ["done", "done", "failed", "failed"]
    # a step too long for the net's springs is refused before the run, with what to set
    assert all("refused" in r[2] and "too long" in r[2] for r in status if r[1] == "failed")
    assert "2 failed" in capsys.readouterr().out
    # a run that never finished (its record lost) and the failed ones run again; not the rest
    done = [k for k, v in states.items() if v == "done"]
    (out / "runs" / done[0] / "result.json").unlink()
    kept = (out / "runs" / done[1] / "result.json").stat().st_mtime_ns
    assert main([*argv[:-3], "--resume", str(out), "--quiet"]) == 0
    assert (out / "runs" / done[1] / "result.json").stat().st_mtime_ns == kept
    assert json.loads((out / "runs" / done[0] / "result.json").read_text())["status"] == "done"
    assert main(argv) == 2  # the folder holds a sweep: --resume or another --out
    assert "holds a sweep" in capsys.readouterr().err


def test_sweep_of_the_twister(tmp_path, capsys):
    habitat = tmp_path / "h.json"
    habitat.write_text(json.dumps({"slab": {"outline": [[0, 0], [20, 0], [20, 12], [0, 12]],
                                            "height": 4.0}}))
    out = tmp_path / "tw"
    assert main(["sweep", "twister", "--habitat", str(habitat), "--vary",
                 "swarm.grow_below=15,20", "--steps", "150", "--workers", "2", "--out",
                 str(out), "--quiet"]) == 0
    rows, _ = check_folder(out, 2)
    assert "out:carried_share" in rows[0] and "in:swarm.grow_below" in rows[0]
    # each run says how many of the model's targets it met, as the saved state does again
    from zora.io import load

    head = rows[0]
    every = []
    for row in rows[1:]:
        run_id = Path(row[-2]).parts[1]  # img: runs/<id>/preview.png
        model = load(out / "runs" / run_id / "state.xml")
        metrics = model.metrics()
        met = sum(t.met(metrics) is True for t in model.targets())
        assert int(row[head.index("out:targets_met")]) == met
        assert int(row[head.index("out:targets")]) == len(model.targets()) > 0
        if met == len(model.targets()):
            every.append(run_id)
    assert f"{len(every)} of 2 runs meet every target" in capsys.readouterr().out


def test_dask_gives_the_same_results_as_the_local_pool(tmp_path):
    distributed = pytest.importorskip("distributed")
    axes = [parse_vary("rows=3,4"), parse_vary("stiffness=50,80")]
    fixed = {"cols": "3"}
    local = Sweep("hanging-net", axes, tmp_path / "local", fixed=fixed, steps=120)
    local.run(LocalPool(2))
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    try:
        remote = Sweep("hanging-net", axes, tmp_path / "dask", fixed=fixed, steps=120)
        executor = DaskExecutor(cluster.scheduler_address)
        try:
            remote.run(executor)
        finally:
            executor.close()
    finally:
        cluster.close()
    assert (tmp_path / "local" / "results.csv").read_text() == \
        (tmp_path / "dask" / "results.csv").read_text()


def test_a_pool_runs_where_the_user_limits_numba_threads(monkeypatch):
    """A worker takes its share of the cores, but never more threads than numba may use:
    with NUMBA_NUM_THREADS=1 in the environment one worker on two cores failed to start
    (numba refused two threads) and every run of a sweep failed."""
    import math

    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")
    pool = LocalPool(1)
    try:
        assert list(pool.map_unordered(math.sqrt, [4.0, 9.0])) in ([2.0, 3.0], [3.0, 2.0])
    finally:
        pool.close()
