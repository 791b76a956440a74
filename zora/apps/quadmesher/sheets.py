"""Flat cutting sheets: every board's outline laid on stock sheets for the CNC.

A board lies on the sheet with its outer face down (``Board.flat``). Its outline is what
the cutter must go round: the outer face's trapezoid with the mitred end lines, widened
where the inner face reaches past it (the hull of the board seen from above). The inner
face is drawn too, so the bevel of each end cut can be read off the sheet.

Placing is shelf by shelf: boards sorted by length, every second one turned half round
so the slanted ends nest, each slid against its neighbour until the two are ``spacing``
apart (shapely distances), a new shelf when a row is full, a new sheet when a sheet is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import MultiPoint, Polygon

from zora.apps.quadmesher.boards import END, START, Board


class SheetError(ValueError):
    """Boards that cannot be laid on sheets of the size asked for."""


@dataclass(frozen=True)
class Placed:
    """One board on a sheet: its outline and inner face (metres, sheet coordinates)."""

    board: Board
    sheet: int
    outline: Polygon
    inner: Polygon


@dataclass(frozen=True)
class Layout:
    """Every board placed, on ``sheets`` sheets of ``width`` x ``height`` metres."""

    placed: list[Placed]
    sheets: int
    width: float
    height: float

    def material_yield(self) -> float:
        """The share of the sheets' area that becomes boards (0..1)."""
        used = sum(p.outline.area for p in self.placed)
        return used / (self.sheets * self.width * self.height) if self.sheets else 0.0

    def summary(self) -> str:
        return (f"{len(self.placed)} boards on {self.sheets} sheets of {self.width:g} x "
                f"{self.height:g} m, material yield {100 * self.material_yield():.1f} %")


def board_outline(board: Board) -> tuple[Polygon, Polygon]:
    """The cutting outline and the inner face of a board, flat (m, board coordinates)."""
    flat = board.flat()
    return MultiPoint(flat.tolist()).convex_hull, Polygon(flat[4:8].tolist())


def _normalised(outline: Polygon, inner: Polygon, turn: bool) -> tuple[Polygon, Polygon]:
    """Turned half round if asked, then moved so its bounding box starts at (0, 0)."""
    if turn:
        outline = affinity.rotate(outline, 180, origin=(0, 0))
        inner = affinity.rotate(inner, 180, origin=(0, 0))
    x0, y0, _, _ = outline.bounds
    return (affinity.translate(outline, -x0, -y0), affinity.translate(inner, -x0, -y0))


def lay_out(boards: list[Board], width: float = 2.5, height: float = 1.25,
            spacing: float = 0.01, margin: float = 0.01) -> Layout:
    """Place every board on sheets ``width`` x ``height`` (m), ``spacing`` apart and
    ``margin`` from the sheet's edges; ``SheetError`` if a board cannot fit one sheet."""
    usable_w, usable_h = width - 2 * margin, height - 2 * margin
    shapes = []
    for b in boards:
        outline, inner = board_outline(b)
        x0, y0, x1, y1 = outline.bounds
        if x1 - x0 > usable_w or y1 - y0 > usable_h:
            raise SheetError(f"board {b.id} ({x1 - x0:.3f} x {y1 - y0:.3f} m) does not fit "
                             f"on a {width:g} x {height:g} m sheet with {margin:g} m margins")
        shapes.append((b, outline, inner, x1 - x0))
    shapes.sort(key=lambda s: (-s[3], s[0].id))
    placed: list[Placed] = []
    sheet, shelf_y, shelf_h, last = 0, margin, 0.0, None
    x_next = margin
    for k, (board, outline, inner) in enumerate((s[0], s[1], s[2]) for s in shapes):
        out, inn = _normalised(outline, inner, turn=k % 2 == 1)
        w, h = out.bounds[2], out.bounds[3]
        if x_next + w > width - margin:  # the shelf is full
            shelf_y += shelf_h + spacing
            x_next, shelf_h, last = margin, 0.0, None
        if shelf_y + h > height - margin:  # the sheet is full
            sheet += 1
            shelf_y, x_next, shelf_h, last = margin, margin, 0.0, None
        x = _slide(out, last, x_next, shelf_y, spacing)
        out = affinity.translate(out, x, shelf_y)
        inn = affinity.translate(inn, x, shelf_y)
        placed.append(Placed(board, sheet, out, inn))
        last = out
        x_next = out.bounds[2] + spacing
        shelf_h = max(shelf_h, h)
    return Layout(placed, sheet + 1 if placed else 0, width, height)


def _slide(shape: Polygon, neighbour: Polygon | None, x: float, y: float,
           spacing: float) -> float:
    """The least x from ``x`` leftwards at which ``shape`` (at height y) stays
    ``spacing`` from ``neighbour``: bisection on the shapely distance."""
    if neighbour is None:
        return x
    lo = max(neighbour.bounds[0], x - shape.bounds[2])  # surely too far left
    hi = x

    def clear(at: float) -> bool:
        return affinity.translate(shape, at, y).distance(neighbour) >= spacing * (1 - 1e-9)

    if clear(lo):
        return lo
    for _ in range(30):
        mid = (lo + hi) / 2
        if clear(mid):
            hi = mid
        else:
            lo = mid
    return hi


def check(layout: Layout, spacing: float) -> None:
    """Raise ``SheetError`` if two outlines on a sheet come closer than ``spacing`` or
    an outline leaves its sheet (a guard the writers run before they write)."""
    sheet_box = shapely.box(0, 0, layout.width, layout.height)
    by_sheet: dict[int, list[Placed]] = {}
    for p in layout.placed:
        if not sheet_box.contains(p.outline):
            raise SheetError(f"board {p.board.id} leaves sheet {p.sheet + 1}")
        by_sheet.setdefault(p.sheet, []).append(p)
    for items in by_sheet.values():
        tree = shapely.STRtree([p.outline for p in items])
        for i, p in enumerate(items):
            for j in tree.query(p.outline.buffer(spacing * 0.999)):
                if j > i and items[j].outline.distance(p.outline) < spacing * 0.999:
                    raise SheetError(f"boards {p.board.id} and {items[j].board.id} are "
                                     f"closer than {spacing:g} m on sheet {p.sheet + 1}")


def label_height(outline: Polygon) -> float:
    """A text height (m) that fits an id of about six characters inside ``outline``."""
    x0, y0, x1, y1 = outline.bounds
    return max(min((y1 - y0) * 0.3, (x1 - x0) / 8), 1e-3)


def label_point(outline: Polygon) -> tuple[float, float]:
    """Where a board's id goes: a point well inside its outline."""
    p = outline.representative_point() if not outline.is_empty else None
    c = outline.centroid
    return (c.x, c.y) if outline.contains(c) else (p.x, p.y)


def sheet_offset(sheet: int, layout: Layout, gap: float = 0.2) -> float:
    """Where sheet number ``sheet`` starts along x (m) when the sheets lie side by side."""
    return sheet * (layout.width + gap)


def angle_text(board: Board) -> str:
    """The board's mitres, for the sheet's notes: ``45.0/44.2 deg``."""
    return f"{board.mitre_deg(START):.1f}/{board.mitre_deg(END):.1f} deg"


def outline_points(polygon: Polygon) -> np.ndarray:
    """The outline's corners (K, 2), counter-clockwise, without the repeated first."""
    ring = shapely.geometry.polygon.orient(polygon, 1.0).exterior.coords
    return np.asarray(ring)[:-1]

