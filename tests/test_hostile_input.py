"""Broken and hostile files: one line naming file, line and reason; exit 2; nothing written."""

from __future__ import annotations

import re

import pytest

import zora
from zora.apps.examples.hanging_net import hanging_net
from zora.cli import main


@pytest.fixture
def good(tmp_path):
    path = tmp_path / "good.xml"
    m = hanging_net(rows=3, cols=3)
    m.add(zora.Particle(position=(1, 2, 3), name="single"))
    zora.save(m, path)
    return path


def mutate(good, tmp_path, old, new, count=1):
    text = good.read_text()
    assert old in text, old
    path = tmp_path / f"bad{len(list(tmp_path.glob('bad*.xml')))}.xml"
    path.write_text(text.replace(old, new, count))
    return path


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
 <!ENTITY lol9 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
]>
<zora format="1"><model type="zora.Model" id="0" next_id="1" name="&lol9;">
<rng state="{}"/></model></zora>
"""

XXE = """<?xml version="1.0"?>
<!DOCTYPE zora [ <!ENTITY secret SYSTEM "file:///etc/passwd"> ]>
<zora format="1"><model type="zora.Model" id="0" next_id="1" name="&secret;">
<rng state="{}"/></model></zora>
"""


def cases(good, tmp_path):
    """(file, expected reason, line or None) for every kind of bad input."""
    text = good.read_text()
    truncated = tmp_path / "truncated.xml"
    truncated.write_text(text[: len(text) // 2])
    laughs = tmp_path / "laughs.xml"
    laughs.write_text(BILLION_LAUGHS)
    xxe = tmp_path / "xxe.xml"
    xxe.write_text(XXE)
    not_zora = tmp_path / "svg.xml"
    not_zora.write_text('<svg xmlns="http://www.w3.org/2000/svg"/>')
    garbage = tmp_path / "garbage.xml"
    garbage.write_bytes(b"\x00\x01 not xml at all")
    return [
        (garbage, "malformed XML", None),
        (truncated, "malformed XML", None),
        (not_zora, "not a ZORA file", 1),
        (mutate(good, tmp_path, 'format="1"', 'format="9"'), "unknown format version '9'", 2),
        (mutate(good, tmp_path, 'type="zora.Gravity"', 'type="evil.Gravity"'),
         "unknown component type 'evil.Gravity'", None),
        (mutate(good, tmp_path, 'target="1"', 'target="99"'), "missing id 99", None),
        (mutate(good, tmp_path, 'coefficient="1.0"', 'coefficient="-1.0"'),
         "below the minimum", None),
        (mutate(good, tmp_path, 'coefficient="1.0"', 'coefficient="thick"'),
         "not a number", None),
        (mutate(good, tmp_path, 'position="1.0 2.0 3.0"', 'position="1.0 nan 3.0"'),
         "NaN or infinite", None),
        (mutate(good, tmp_path, "0.0 0.0 0.0\n", "0.0 inf 0.0\n"), "NaN or infinite", None),
        (mutate(good, tmp_path, 'name="single"', 'name="single" colour="red"'),
         "no saved property 'colour'", None),
        (mutate(good, tmp_path, 'shape="9 3"', 'shape="10 3"'), "needs 30 values", None),
        (mutate(good, tmp_path, 'id="5"', 'id="4"'), "duplicate id 4", None),
        (mutate(good, tmp_path, 'dt="0.005"', 'dt="0.0"'), "below the minimum", None),
        (laughs, "document type declarations", 2),
        (xxe, "document type declarations", 2),
        (tmp_path / "absent.xml", "no such file", None),
    ]


def test_every_bad_file_is_rejected_by_load(good, tmp_path):
    for path, reason, line in cases(good, tmp_path):
        with pytest.raises(zora.FileFormatError) as info:
            zora.load(path)
        message = str(info.value)
        assert message.startswith(str(path)), message
        assert reason in message, (reason, message)
        assert "\n" not in message
        if line is not None:
            assert message.startswith(f"{path}:{line}:"), message
        elif "malformed" in reason or "missing" in reason or "type" in reason:
            assert re.match(rf"{re.escape(str(path))}:\d+: ", message), message


def test_cli_rejects_each_without_traceback_or_writes(good, tmp_path, capsys):
    out = tmp_path / "out.xml"
    out.write_text("keep me")
    for path, reason, _ in cases(good, tmp_path):
        for argv in (["run", str(path), "--steps", "1", "--out", str(out)],
                     ["export", str(path), "--to", "obj", "-o", str(out)],
                     ["export", str(path), "--xsl", "particles-csv", "-o", str(out)],
                     ["validate", str(path)]):
            code = main(argv)
            _, err = capsys.readouterr()
            assert code == 2, (argv, err)
            assert reason in err and "Traceback" not in err, (argv, err)
            assert out.read_text() == "keep me"


def test_entities_are_never_expanded_or_read(tmp_path):
    from lxml import etree

    from zora.io.safexml import parse_bytes, safe_parser

    with pytest.raises(zora.FileFormatError):
        parse_bytes(XXE.encode(), tmp_path / "x.xml")
    # and the parser itself, were a DOCTYPE to slip through, resolves nothing
    inner = ('<?xml version="1.0"?><!DOCTYPE zora [ <!ENTITY secret SYSTEM '
             '"file:///etc/passwd"> ]><zora format="1">&secret;</zora>')
    root = etree.fromstring(inner.encode(), safe_parser())
    assert b"root:" not in etree.tostring(root)


def test_hostile_stylesheets_are_sandboxed(good, tmp_path, capsys):
    out = tmp_path / "out.txt"
    sheets = {
        "read": "<xsl:value-of select=\"document('/etc/passwd')\"/>",
        "network": "<xsl:value-of select=\"document('http://127.0.0.1:9/x.xml')\"/>",
        "write": '<exsl:document href="{$p}" xmlns:exsl="http://exslt.org/common">x'
                 "</exsl:document>",
    }
    for name, body in sheets.items():
        sheet = tmp_path / f"{name}.xsl"
        sheet.write_text(
            '<xsl:stylesheet version="1.0" xmlns:xsl="http://www.w3.org/1999/XSL/Transform" '
            'xmlns:exsl="http://exslt.org/common" extension-element-prefixes="exsl">'
            f'<xsl:variable name="p" select="\'{tmp_path}/written.txt\'"/>'
            f'<xsl:template match="/">{body}</xsl:template></xsl:stylesheet>')
        code = main(["export", str(good), "--xsl", str(sheet), "-o", str(out)])
        _, err = capsys.readouterr()
        assert code == 2, (name, err)
        assert str(sheet) in err and err.count("\n") == 1 and "root:" not in err
        assert not out.exists() and not (tmp_path / "written.txt").exists()
    bad = tmp_path / "bad.xsl"
    bad.write_text("<xsl:stylesheet version='1.0' xmlns:xsl='http://www.w3.org/1999/XSL/"
                   "Transform'><xsl:template match='/'><xsl:value-of select='((('/></xsl:template>"
                   "</xsl:stylesheet>")
    assert main(["export", str(good), "--xsl", str(bad), "-o", str(out)]) == 2
    assert "not a valid XSLT" in capsys.readouterr().err


def test_mesh_faces_that_name_nodes_it_does_not_have_are_one_line(tmp_path, capsys):
    """A mesh's faces are node indices: one beyond the nodes used to pass ``zora validate``
    and fail at the first step as an internal error. The faces are set once the whole
    model is built, so their rule sees the nodes."""
    from zora.apps.quadmesher import quadmesher

    m = quadmesher()
    m.run(steps=5)
    good = tmp_path / "mesh.xml"
    zora.save(m, good)
    nodes = len(m.find("mesher").nodes)
    text = good.read_text()
    start = text.index('<array name="faces"')
    head, tail = text[: text.index(">", start) + 1], text[text.index(">", start) + 1:]
    bad = tmp_path / "bad.xml"
    bad.write_text(head + f"{nodes + 7} " + tail.split(" ", 1)[1])
    out = tmp_path / "out.obj"
    for argv in (["validate", str(bad)], ["export", str(bad), "--to", "obj", "-o", str(out)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"faces: node index {nodes + 7} is beyond its {nodes} nodes" in err
        assert err.count("\n") == 1 and f"{bad}:" in err and "Traceback" not in err
    assert not out.exists()
    assert zora.load(good).find("mesher").faces.max() < nodes  # the good file still loads


def test_a_memory_of_splits_that_names_missing_nodes_or_lacks_times_is_one_line(tmp_path,
                                                                                capsys):
    """The mesher's memory of its recent splits (node indices, and a time per split):
    an index beyond the nodes, or a count of times that is not the count of splits, is
    refused at load with the file, place and reason, before any step."""
    from zora.apps.quadmesher import quadmesher

    m = quadmesher()
    m.find("mesher").strips_to_mean_edge = False  # where the built-in undoes splits
    m.run(steps=1630)  # 0.02 s after a split, with nodes marked by undone ones
    mesher = m.find("mesher")
    splits = len(mesher.recent_splits)
    assert splits and len(mesher.unsplit_nodes)
    good = tmp_path / "mesh.xml"
    zora.save(m, good)
    nodes = len(mesher.nodes)
    text = good.read_text()

    def changed(name: str, shape: str, body: str) -> str:
        start = text.index(f'<array name="{name}"')
        head = text[:start] + f'<array name="{name}" dtype="{mesher.properties()[name].dtype}"'
        return f'{head} shape="{shape}">{body}' + text[text.index("</array>", start):]

    marked = mesher.unsplit_nodes.tolist()
    cases = [(changed("unsplit_nodes", str(len(marked)),
                      " ".join(map(str, [nodes + 3, *marked[1:]]))),
              f"unsplit_nodes: node index {nodes + 3} is beyond its {nodes} nodes"),
             (changed("recent_split_times", str(splits + 1),
                      " ".join(["16.0"] * (splits + 1))),
              f"{splits} recent splits but {splits + 1} of the other")]
    for body, reason in cases:
        bad = tmp_path / "bad.xml"
        bad.write_text(body)
        assert main(["validate", str(bad)]) == 2
        err = capsys.readouterr().err
        assert reason in err and f"{bad}:" in err and err.count("\n") == 1
    assert zora.load(good).find("mesher").unsplit_nodes.max() < nodes
