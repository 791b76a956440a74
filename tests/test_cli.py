"""The zora command: list, run, info, errors and exit codes."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from zora.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_list_names_the_shipped_models(capsys):
    code, out, _ = run(capsys, "list")
    assert code == 0 and out.startswith("hanging-net ")


def test_run_until_stable_prints_summary(capsys):
    code, out, _ = run(capsys, "run", "hanging-net", "--until-stable", "--set", "rows=6",
                       "--set", "cols=5")
    assert code == 0
    assert "settled" in out and "bodies            30" in out


def test_run_json_is_one_object_and_overrides_apply(capsys):
    code, out, _ = run(capsys, "run", "hanging-net", "--steps", "20", "--json",
                       "--set", "rows=3", "--set", "edges.stiffness=50", "--seed", "4")
    assert code == 0
    data = json.loads(out)
    assert data["steps_run"] == 20 and data["bodies"] == 3 * 20 and data["springs"] > 0


def test_user_model_file(tmp_path, capsys):
    path = tmp_path / "mine.py"
    path.write_text(textwrap.dedent("""
        import zora

        def build(height: float = 2.0):
            m = zora.Model(dt=1e-2)
            p = m.add(zora.Particle(position=(0, 0, height)))
            m.add(zora.Gravity(p))
            return m
    """))
    code, out, _ = run(capsys, "run", f"{path}:build", "--steps", "10", "--json",
                       "--set", "height=5")
    assert code == 0 and json.loads(out)["bodies"] == 1


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "nowhere"], "unknown model 'nowhere'"),
        (["run", "hanging-net", "--set", "bogus=1"], "has no parameter 'bogus'"),
        (["run", "hanging-net", "--set", "rows=many"], "expected a whole number"),
        (["run", "hanging-net", "--set", "rows"], "expected name=value"),
        (["run", "hanging-net", "--set", "edges.stiffness=-3"], "below the minimum"),
        (["run", "hanging-net", "--set", "corners=3"], "corners must be 2 or 4"),
        (["run", "missing.py:build"], "no such file"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    code, _out, err = run(capsys, *argv)
    assert code == 2
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_info_json(capsys):
    code, out, _ = run(capsys, "info", "--json")
    data = json.loads(out)
    assert code == 0 and "hanging-net" in data["models"] and data["version"]


def test_console_script_exit_code_and_no_traceback():
    proc = subprocess.run([sys.executable, "-m", "zora", "run", "nope"], capture_output=True,
                          text=True, env={"NO_COLOR": "1", "PATH": ""})
    assert proc.returncode == 2
    assert proc.stderr.startswith("zora: error: unknown model") and "Traceback" not in proc.stderr
    assert proc.stdout == ""


def test_info_on_a_saved_file(tmp_path, capsys):
    import zora
    from zora.apps.examples.hanging_net import hanging_net

    path = tmp_path / "s.xml"
    zora.save(hanging_net(rows=3, cols=4), path)
    code, out, _ = run(capsys, "info", str(path), "--json")
    data = json.loads(out)
    assert code == 0 and data["bodies"] == 12 and data["springs"] == 17
    code, _, err = run(capsys, "info", str(tmp_path / "none.xml"))
    assert code == 2 and "no such file" in err


def test_info_says_which_of_the_models_targets_are_met(tmp_path, capsys):
    import zora
    from zora.apps.catalog import build_model

    _, model = build_model("twister")
    model.run(60)  # far from carried: the first columns have hardly grown
    path = tmp_path / "t.xml"
    zora.save(model, path)
    code, out, _ = run(capsys, "info", str(path))
    assert code == 0
    assert "  carried_share >= 0.99" in out and "NOT MET" in out
    assert out.index("targets:") < out.index("components")
    code, out, _ = run(capsys, "info", str(path), "--json")
    targets = {t["target"]: t["met"] for t in json.loads(out)["targets"]}
    assert targets == {"carried_share >= 0.99": False, "violations <= 0": True,
                       "economy <= 1.2": True}
    code, out, _ = run(capsys, "info", "hanging-net")  # no targets stated: none printed
    assert code == 0 and "targets:" not in out


def test_a_reader_that_goes_away_is_not_an_error():
    """`zora info twister | head -1`: the pipe closes before zora has written; zora stops
    quietly with exit 0 (it printed "zora: error: [Errno 32] Broken pipe" and exit 2, the
    OSError handler catching BrokenPipeError before its own)."""
    proc = subprocess.Popen([sys.executable, "-m", "zora", "info", "twister"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the first line
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 0, err
    assert "error" not in err, err


def test_a_sweep_into_a_file_is_refused_and_the_file_kept(capsys, tmp_path):
    out = tmp_path / "notes.txt"
    out.write_text("mine")
    code, _out, err = run(capsys, "sweep", "hanging-net", "--vary", "rows=10,12",
                          "--steps", "5", "--out", str(out))
    assert code == 2 and "is a file, not a folder" in err and err.count("\n") == 1
    assert out.read_text() == "mine"
