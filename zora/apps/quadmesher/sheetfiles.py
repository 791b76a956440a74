"""The cutting sheets as files: DXF for the CAM software, SVG to look at and print.

Both draw the same ``Layout``: each sheet's edge, each board's outline as one closed
polyline, its inner face (the other side of the bevel) and its id inside it. Sheets lie
side by side along x, 0.2 m apart. DXF sheets are in millimetres by default, as CAM
software expects (``--opt units=m`` for metres); the header says which.
"""

from __future__ import annotations

import os
from typing import Any
from xml.sax.saxutils import escape

from zora.apps.quadmesher.frames import is_quadmesher, model_boards
from zora.apps.quadmesher.sheets import (
    Layout,
    angle_text,
    check,
    label_height,
    label_point,
    lay_out,
    outline_points,
    sheet_offset,
)
from zora.io.atomic import write_text_atomic
from zora.io.exporters import Option, register_exporter

SHEET_OPTIONS = (
    Option("sheet_width", float, 2.5, "stock sheet width", 0.05, 100.0, unit="m"),
    Option("sheet_height", float, 1.25, "stock sheet height", 0.05, 100.0, unit="m"),
    Option("spacing", float, 0.01, "least gap between two outlines (tool and margin)",
           0.0, 1.0, unit="m"),
    Option("margin", float, 0.01, "gap from the sheet's edge", 0.0, 1.0, unit="m"),
)
UNITS = {"mm": (1000.0, 4), "m": (1.0, 6)}  # scale from metres, $INSUNITS code


def model_layout(model: Any, sheet_width: float, sheet_height: float, spacing: float,
                 margin: float) -> Layout:
    """Every board of the model laid on sheets, checked (no overlaps, all on a sheet)."""
    layout = lay_out(model_boards(model), sheet_width, sheet_height, spacing, margin)
    check(layout, spacing)
    return layout


def write_sheets_dxf(model: Any, path: str | os.PathLike[str], sheet_width: float = 2.5,
                     sheet_height: float = 1.25, spacing: float = 0.01, margin: float = 0.01,
                     units: str = "mm") -> str:
    """The sheets as a DXF drawing: layers SHEETS, CUT (closed outlines), INNER_FACE,
    IDS (text) and NOTES (mitre angles), in ``units``."""
    import ezdxf

    from zora.io.exporters.dxffile import add_layer, new_drawing, save_drawing

    layout = model_layout(model, sheet_width, sheet_height, spacing, margin)
    scale, insunits = UNITS[units]
    doc = new_drawing()
    doc.header["$INSUNITS"] = insunits
    if units == "mm":
        doc.units = ezdxf.units.MM
    msp = doc.modelspace()
    for name, rgb in (("SHEETS", (127, 127, 127)), ("CUT", (214, 39, 40)),
                      ("INNER_FACE", (31, 119, 180)), ("IDS", (0, 0, 0)),
                      ("NOTES", (44, 160, 44))):
        add_layer(doc, name, rgb)

    def pts(xy: Any, sheet: int) -> list[tuple[float, float]]:
        dx = sheet_offset(sheet, layout)
        return [((x + dx) * scale, y * scale) for x, y in xy]

    for s in range(layout.sheets):
        corners = [(0, 0), (layout.width, 0), (layout.width, layout.height),
                   (0, layout.height)]
        msp.add_lwpolyline(pts(corners, s), close=True, dxfattribs={"layer": "SHEETS"})
        msp.add_text(f"sheet {s + 1} of {layout.sheets}", height=0.03 * scale,
                     dxfattribs={"layer": "SHEETS"}).set_placement(
            pts([(0, layout.height + 0.02)], s)[0])
    for p in layout.placed:
        msp.add_lwpolyline(pts(outline_points(p.outline), p.sheet), close=True,
                           dxfattribs={"layer": "CUT"})
        msp.add_lwpolyline(pts(outline_points(p.inner), p.sheet), close=True,
                           dxfattribs={"layer": "INNER_FACE"})
        h = label_height(p.outline)
        x, y = label_point(p.outline)
        msp.add_text(p.board.id, height=h * scale, dxfattribs={"layer": "IDS"}).set_placement(
            pts([(x, y)], p.sheet)[0], align=ezdxf.enums.TextEntityAlignment.MIDDLE_CENTER)
        msp.add_text(angle_text(p.board), height=h * 0.5 * scale,
                     dxfattribs={"layer": "NOTES"}).set_placement(
            pts([(x, y - 0.9 * h)], p.sheet)[0],
            align=ezdxf.enums.TextEntityAlignment.MIDDLE_CENTER)
    save_drawing(doc, path)
    return layout.summary()


def write_sheets_svg(model: Any, path: str | os.PathLike[str], sheet_width: float = 2.5,
                     sheet_height: float = 1.25, spacing: float = 0.01,
                     margin: float = 0.01) -> str:
    """The sheets as one SVG in millimetres, sheets one above the other, to print."""
    layout = model_layout(model, sheet_width, sheet_height, spacing, margin)
    gap = 0.1
    W, H = layout.width, layout.sheets * (layout.height + gap)
    mm = 1000.0
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W * mm:.1f}mm" '
           f'height="{H * mm:.1f}mm" viewBox="0 0 {W * mm:.1f} {H * mm:.1f}">',
           f"<title>{escape(model.name)}: {escape(layout.summary())}</title>",
           '<style>.sheet{fill:none;stroke:#888;stroke-width:1}'
           '.cut{fill:#f3e3cc;stroke:#c0392b;stroke-width:0.6}'
           '.inner{fill:none;stroke:#1f77b4;stroke-width:0.4;stroke-dasharray:3 2}'
           'text{font-family:sans-serif;text-anchor:middle;dominant-baseline:middle}</style>']

    def path_d(xy: Any, top: float) -> str:
        # SVG's y runs down: flip each sheet so it reads as the DXF does
        return "M" + " L".join(f"{x * mm:.2f},{(top + layout.height - y) * mm:.2f}"
                               for x, y in xy) + " Z"

    for s in range(layout.sheets):
        top = s * (layout.height + gap)
        out.append(f'<rect class="sheet" x="0" y="{top * mm:.1f}" width="{W * mm:.1f}" '
                   f'height="{layout.height * mm:.1f}"/>')
        out.append(f'<text x="{W * mm / 2:.1f}" y="{(top + layout.height + gap / 2) * mm:.1f}"'
                   f' font-size="30">sheet {s + 1} of {layout.sheets}</text>')
    for p in layout.placed:
        top = p.sheet * (layout.height + gap)
        out.append(f'<path class="cut" d="{path_d(outline_points(p.outline), top)}"/>')
        out.append(f'<path class="inner" d="{path_d(outline_points(p.inner), top)}"/>')
        x, y = label_point(p.outline)
        h = label_height(p.outline)
        out.append(f'<text x="{x * mm:.1f}" y="{(top + layout.height - y) * mm:.1f}" '
                   f'font-size="{h * mm:.1f}">{escape(p.board.id)}</text>')
    out.append("</svg>")
    write_text_atomic(path, "\n".join(out) + "\n")
    return layout.summary()


register_exporter("sheets-dxf", write_sheets_dxf,
                  "QuadMesher: every board's flat outline on stock sheets, for the CNC",
                  applies=is_quadmesher, suffix=".dxf",
                  options=(*SHEET_OPTIONS, Option("units", str, "mm", "drawing units",
                                                  choices=tuple(UNITS))))
register_exporter("sheets-svg", write_sheets_svg,
                  "QuadMesher: the cutting sheets as SVG (millimetres), to print",
                  applies=is_quadmesher, suffix=".svg", options=SHEET_OPTIONS)
