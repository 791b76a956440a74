"""Every mistake a user makes is caught before a run: one line naming the place and the
reason, the exit status that says what kind of failure it is, and no file changed.

One test per row of the table of slips collected from new users (issue 17)."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import SMALL_HABITAT

import zora
from zora.cli import EXIT_CODE, EXIT_FAILED, EXIT_USAGE, main
from zora.view.address import AddressError, check_address


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str) -> bool:
    return err.count("\n") == 1 and "Traceback" not in err


def test_a_habitat_polygon_that_crosses_itself_is_refused_with_the_crossing(tmp_path, capsys):
    data = json.loads(json.dumps(SMALL_HABITAT))
    data["slab"]["outline"] = [[0, 0], [30, 0], [5, 22], [30, 30]]  # a lopsided bow tie
    plan = tmp_path / "bowtie.json"
    plan.write_text(json.dumps(data))
    out = tmp_path / "state.xml"
    out.write_text("kept")
    code, _, err = run(capsys, "run", "twister", "--habitat", plan, "--steps", 1, "--out", out)
    assert code == EXIT_USAGE and one_line(err)
    assert "crosses itself" in err and "14.0" in err and str(plan) in err  # at (14.04, 14.04)
    assert out.read_text() == "kept"


def test_a_scene_opening_too_large_for_the_sphere_is_refused(tmp_path, capsys):
    from zora.apps.quadmesher.scene import window

    c = [0.0, 0.0, 1.0]
    scene = {"radius": 2.0, "centre": c, "floor_z": 0.0,
             "openings": [window(np.array(c), 0, 40, 170, 30, 2.0)]}
    path = tmp_path / "wide.json"
    path.write_text(json.dumps(scene))
    code, _, err = run(capsys, "run", "quadmesher", "--scene", path, "--steps", 1)
    assert code == EXIT_USAGE and one_line(err)
    assert "openings[0]" in err and "degrees" in err and str(path) in err


def test_an_edge_length_of_zero_is_refused_not_read_as_the_scenes(capsys):
    code, _, err = run(capsys, "run", "quadmesher", "--set", "edge_length=0", "--steps", 1)
    assert code == EXIT_USAGE and one_line(err) and "edge_length must lie in" in err
    code, out, _ = run(capsys, "info", "quadmesher", "--json")  # none given: the scene's
    mesher = next(m for m in json.loads(out)["components"]["members"]
                  if m["type"] == "QuadMesher")
    assert {"name": "edge_length", "value": 0.4}.items() <= \
        next(p for p in mesher["properties"] if p["name"] == "edge_length").items()


def test_a_sweep_of_an_unknown_parameter_fails_before_any_run(tmp_path, capsys):
    out = tmp_path / "sweep"
    code, _, err = run(capsys, "sweep", "hanging-net", "--vary", "nosuch=1,2", "--out", out)
    assert code == EXIT_USAGE and one_line(err) and "no parameter 'nosuch'" in err
    assert not out.exists()
    code, _, err = run(capsys, "sweep", "hanging-net", "--vary", "rows=3,4",
                       "--vary", "edges.stiffness=-1,5", "--out", out)
    assert code == EXIT_USAGE and "edges.stiffness=-1" in err and "below the minimum" in err
    assert not out.exists()


def test_samples_of_a_list_run_each_value_once_and_resume_reads_the_plan(tmp_path, capsys):
    out = tmp_path / "sweep"
    code, _, err = run(capsys, "sweep", "hanging-net", "--vary", "rows=3,4,5", "--samples", 5,
                       "--steps", 5, "--workers", 1, "--out", out, "--quiet")
    assert code == 0 and "5 samples give 3 different variants" in err
    plan = json.loads((out / "sweep.json").read_text())
    rows = [v["params"]["rows"] for v in plan["variants"]]
    assert sorted(rows) == [3, 4, 5]
    (out / "runs" / plan["variants"][1]["id"] / "result.json").unlink()  # one unfinished
    code, printed, _ = run(capsys, "sweep", "hanging-net", "--resume", out, "--workers", 1,
                           "--quiet")
    assert code == 0 and printed.startswith("3 runs: 3 done")
    code, _, err = run(capsys, "sweep", "quadmesher", "--resume", out)
    assert code == EXIT_USAGE and "of hanging-net" in err


def test_a_sweep_whose_runs_all_fail_exits_1(tmp_path, capsys):
    code, out, _ = run(capsys, "sweep", "hanging-net", "--vary", "stiffness=1e9,2e9", "--set",
                       "dt=1", "--steps", 40, "--workers", 1, "--out", tmp_path / "s",
                       "--quiet")
    assert code == EXIT_FAILED and "0 done, 2 failed" in out


def test_an_error_in_the_users_model_code_is_one_line_with_file_and_line(tmp_path, capsys):
    path = tmp_path / "my_model.py"
    path.write_text(textwrap.dedent("""\
        import zora

        def build():
            table = {}
            return table["missing"]
        """))
    code, _, err = run(capsys, "run", f"{path}:build", "--steps", 1)
    assert code == EXIT_CODE and one_line(err)
    assert f"{path}:5: KeyError: 'missing'" in err and "--traceback" in err
    # and the whole trace on request
    proc = subprocess.run([sys.executable, "-m", "zora", "run", f"{path}:build", "--traceback"],
                          capture_output=True, text=True)
    assert proc.returncode != 0 and "Traceback" in proc.stderr and "KeyError" in proc.stderr


def test_a_model_file_without_its_function_gets_a_hint(tmp_path, capsys):
    path = tmp_path / "my_model.py"
    path.write_text("import zora\n\ndef build():\n    return zora.Model()\n")
    code, _, err = run(capsys, "run", path)
    assert code == EXIT_USAGE and one_line(err)
    assert f"{path}:function" in err and "functions in it: build" in err


def test_an_address_that_is_not_this_machines_is_refused_at_once(capsys):
    code, _, err = run(capsys, "view", "hanging-net", "--host", "192.0.2.1")
    assert code == EXIT_USAGE and one_line(err) and "not an address of this machine" in err
    code, _, err = run(capsys, "view", "hanging-net", "--host", "nosuch.invalid")
    assert code == EXIT_USAGE and "not a known host" in err


def test_a_busy_port_is_an_error_unless_the_next_free_one_is_asked_for(capsys):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code, _, err = run(capsys, "view", "hanging-net", "--port", port)
        assert code == EXIT_USAGE and one_line(err) and "already in use" in err
        assert "--next-free-port" in err
        check_address("127.0.0.1", port, next_free=True)  # then the server moves on
    with pytest.raises(AddressError, match=r"0\.\.65535"):
        check_address("127.0.0.1", 70000)


def test_an_export_onto_its_own_input_is_refused_and_the_state_kept(tmp_path, capsys):
    state = tmp_path / "state.xml"
    zora.save(zora.Model(), state)
    before = state.read_bytes()
    (tmp_path / "link.xml").symlink_to(state)
    for target in (state, tmp_path / "." / "state.xml", tmp_path / "link.xml"):
        code, _, err = run(capsys, "export", state, "--to", "csv", "-o", target)
        assert code == EXIT_USAGE and one_line(err) and "is the input file" in err
    code, _, err = run(capsys, "export", state, "--xsl", "csv", "-o", state)
    assert code == EXIT_USAGE
    assert state.read_bytes() == before


def test_an_export_to_a_folder_says_folder(tmp_path, capsys):
    state = tmp_path / "state.xml"
    zora.save(zora.Model(), state)
    code, _, err = run(capsys, "export", state, "--to", "csv", "-o", tmp_path)
    assert code == EXIT_USAGE and one_line(err) and "is a folder" in err and ".tmp" not in err


def test_validate_on_a_folder_says_folder(tmp_path, capsys):
    code, _, err = run(capsys, "validate", tmp_path)
    assert code == EXIT_USAGE and one_line(err) and "is a folder" in err


@pytest.mark.parametrize(("argv", "message"), [
    (["run", "hanging-net", "--steps", "-1"], "argument --steps: -1 is below 0"),
    (["run", "hanging-net", "--tolerance", "-1"], "argument --tolerance"),
    (["run", "hanging-net", "--tolerance", "nan"], "argument --tolerance"),
    (["run", "hanging-net", "--max-steps", "0"], "argument --max-steps: 0 is below 1"),
    (["sweep", "hanging-net", "--samples", "0"], "argument --samples"),
    (["view", "hanging-net", "--steps-per-frame", "0"], "argument --steps-per-frame"),
])
def test_argument_errors_are_the_subcommands(capsys, argv, message):
    with pytest.raises(SystemExit) as info:
        main(argv)
    err = capsys.readouterr().err
    assert info.value.code == EXIT_USAGE
    assert f"zora {argv[0]}: error: {message}" in err and f"zora {argv[0]} --help" in err
    assert one_line(err)  # no usage block before it


@pytest.mark.parametrize("argv", [["frobnicate"], ["run"], ["run", "twister", "--steps", "x"],
                                  ["sweep", "twister", "--workers", "many"]])
def test_every_argument_error_is_one_line(capsys, argv):
    with pytest.raises(SystemExit) as info:
        main(argv)
    err = capsys.readouterr().err
    assert info.value.code == EXIT_USAGE and one_line(err) and ": error: " in err


def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out == f"zora {zora.__version__}\n"


def test_info_lists_a_models_components_with_units_ranges_and_docs(capsys):
    code, out, _ = run(capsys, "info", "twister")
    assert code == 0
    assert "twister/swarm · ColumnSwarm" in out
    assert "max_tilt_deg = 10  (float, deg, 0..45)  largest tilt" in out
    code, out, _ = run(capsys, "info", "quadmesher", "--set", "mesher.growth_rate=0.2",
                       "--json")
    data = json.loads(out)
    mesher = next(m for m in data["components"]["members"] if m["type"] == "QuadMesher")
    rate = next(p for p in mesher["properties"] if p["name"] == "growth_rate")
    assert rate == {"name": "growth_rate", "kind": "float", "unit": "m/s", "min": 0.0,
                    "max": 100.0, "choices": None, "value": 0.2, "readonly": False,
                    "doc": "how fast the radius grows"}


def test_help_on_a_component_class_lists_its_properties():
    doc = zora.Spring.__doc__
    assert "Properties:" in doc
    assert "stiffness (float, N/m, 0..): force per metre of extension" in doc
    assert "mass (float, kg, 1e-09..): mass" in zora.Particle.__doc__


def test_state_the_model_keeps_is_read_only_to_users(capsys):
    code, _, err = run(capsys, "run", "quadmesher", "--set", "mesher.last_check=5",
                       "--steps", 1)
    assert code == EXIT_USAGE and one_line(err) and "read-only" in err
    code, out, _ = run(capsys, "info", "twister")
    assert "last_event = 0  (float, s, 0.., read-only)" in out
    from zora.apps.catalog import build_model

    swarm = build_model("twister")[1].find("swarm")
    with pytest.raises(AttributeError, match="read-only"):
        swarm.last_event = 3.0


def test_an_unreachable_cluster_is_bad_input_and_nothing_written(tmp_path, capsys):
    pytest.importorskip("distributed")
    with socket.socket() as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    out = tmp_path / "s"
    code, _, err = run(capsys, "sweep", "hanging-net", "--vary", "rows=3,4", "--steps", 5,
                       "--scheduler", f"tcp://127.0.0.1:{port}", "--out", out)
    assert code == EXIT_USAGE and "cannot reach the dask scheduler" in err
    assert not out.exists()


def test_bulk_state_is_refused_on_the_command_line_in_one_line(capsys):
    code, _, err = run(capsys, "run", "quadmesher", "--set", "mesher.faces=1,2,3,4",
                       "--steps", 1)
    assert code == EXIT_USAGE and one_line(err)
    assert "mesher.faces: an array (bulk state, N x 4 int64) cannot be set" in err
