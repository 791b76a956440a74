"""The pavilion's boards as solids: one geometry for the 3D model, the cut list and the sheets.

Each kept quad of the mesh is a frame of four boards. A board runs along one edge a-b of
its quad and stands perpendicular on the sphere: its outer face lies in the plane through
a, b and the sphere's centre, and reaches ``depth`` inwards along the radii at a and b. It
is ``thickness`` thick towards the inside of its quad. Two boards of a frame meet at a
node in a true mitre: the plane through the node's radius that halves the angle between
the two boards' faces, so they touch along that plane and never overlap. Boards of
neighbouring frames share the outer plane of their common edge, back to back.

Every board is a convex hexahedron with six planar faces, its eight corners found by
intersecting those planes; the cut list's lengths and angles are measured on the same
corners (``Board``), so the 3D files and the cut list cannot disagree.

Corner numbering of ``Board.vertices`` (outer face 0-3, inner face 4-7)::

    0 start, top    1 end, top      2 end, bottom    3 start, bottom   (outer face)
    4..7 the same on the inner face
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from zora.physics.numerics import dot

# the six faces by corner number: outer, inner, top, bottom, start end, end end
_FACES = ((0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (3, 2, 6, 7), (0, 3, 7, 4), (1, 2, 6, 5))
OUTER, INNER, TOP, BOTTOM, START, END = range(6)


@dataclass(frozen=True)
class Board:
    """One board: its id, frame and side, its corners (8, 3) in metres and its faces."""

    id: str
    frame: int
    side: int
    vertices: np.ndarray
    faces: tuple[tuple[int, ...], ...]  # six quads, counter-clockwise seen from outside

    def length_outer(self) -> float:
        """Length (m) of the board's outer top arris: the mesh edge."""
        return float(np.linalg.norm(self.vertices[1] - self.vertices[0]))

    def length_inner(self) -> float:
        """Length (m) of the inner top arris, shortened by the mitres."""
        return float(np.linalg.norm(self.vertices[5] - self.vertices[4]))

    def thickness(self) -> float:
        """Distance (m) between the outer and inner face planes."""
        n = self.face_normal(OUTER)
        return float(abs(n @ (self.vertices[4] - self.vertices[0])))

    def depth(self) -> float:
        """Length (m) of the outer face's start edge, along the sphere's radius."""
        return float(np.linalg.norm(self.vertices[3] - self.vertices[0]))

    def face_normal(self, face: int) -> np.ndarray:
        """Outward unit normal of one face (Newell's method over its four corners)."""
        p = self.vertices[list(self.faces[face])]
        q = np.roll(p, -1, axis=0)
        n = np.array([((p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])).sum(),
                      ((p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])).sum(),
                      ((p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1])).sum()])
        return n / np.linalg.norm(n)

    def mitre_deg(self, end: int) -> float:
        """The mitre at one end (``START`` or ``END``): the angle (deg) between that end
        cut and the outer face, inside the board (45 where a frame corner is square)."""
        cos = self.face_normal(OUTER) @ self.face_normal(end)
        return 180.0 - math.degrees(math.acos(max(-1.0, min(1.0, float(cos)))))

    def face_angle_deg(self, end: int) -> float:
        """The corner angle (deg) of the outer face at one end's top: between the mesh
        edge and the radius the end runs along (under 90 on a sphere)."""
        v = self.vertices
        top, other, down = (v[0], v[1], v[3]) if end == START else (v[1], v[0], v[2])
        x, y = other - top, down - top
        cos = x @ y / (np.linalg.norm(x) * np.linalg.norm(y))
        return math.degrees(math.acos(max(-1.0, min(1.0, float(cos)))))

    def volume(self) -> float:
        """Volume (m^3) of the solid (divergence theorem over its faces)."""
        total = 0.0
        for f in self.faces:
            p = self.vertices[list(f)]
            for k in (1, 2):
                total += float(np.dot(p[0], _cross(p[k], p[k + 1])))
        return total / 6.0

    def flat(self) -> np.ndarray:
        """All eight corners (8, 2) in metres in the plane of the outer face: x along the
        mesh edge from the start, y from the edge towards the sphere's centre. This is
        how the board lies on a stock sheet (outer face down)."""
        v = self.vertices
        ex = (v[1] - v[0]) / np.linalg.norm(v[1] - v[0])
        n = self.face_normal(OUTER)
        ey = _cross(n, ex)
        if ey @ (v[3] - v[0]) < 0:
            ey = -ey
        d = v - v[0]
        return np.stack([d @ ex, d @ ey], axis=1)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors (``np.cross`` costs ten times more on one pair)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _meet(normals: list[np.ndarray], points: list[np.ndarray]) -> np.ndarray:
    """The point on three planes, each given by a normal and a point on it."""
    A = np.array(normals)
    b = np.array([n @ p for n, p in zip(normals, points, strict=True)])
    return np.linalg.solve(A, b)


def frame_boards(corners: np.ndarray, centre: np.ndarray, depth: float, thickness: float,
                 frame: int, frame_id: str) -> list[Board]:
    """The four boards of one quad frame (corners (4, 3) in metres, in order round it)."""
    p = np.asarray(corners, dtype=float)
    mid = p.mean(axis=0)
    radial = [_unit(q - centre) for q in p]
    normals = []  # per side: unit normal of the outer plane, into the quad
    for k in range(4):
        a, b = p[k], p[(k + 1) % 4]
        n = _cross(a - centre, b - centre)
        n = _unit(n)
        if n @ (mid - (a + b) / 2) < 0:
            n = -n
        normals.append(n)

    def mitre(k: int, at: int, toward: int) -> np.ndarray:
        """Normal of the mitre plane of side k at corner ``at``, pointing away from the
        board (the board is where m . (x - corner) <= 0)."""
        other = normals[(k - 1) % 4] if at == k else normals[(k + 1) % 4]
        m = normals[k] - other
        if np.linalg.norm(m) < 1e-9:  # a straight corner: a square cut
            return _unit(p[at] - p[toward])
        return _unit(m)

    boards = []
    for k in range(4):
        i, j = k, (k + 1) % 4
        a, b = p[i], p[j]
        n = normals[k]
        a_d, b_d = a - depth * radial[i], b - depth * radial[j]
        top_n = _unit(_cross(b - a, n))
        bottom_n = _unit(_cross(b_d - a_d, n))
        m_a, m_b = mitre(k, i, j), mitre(k, j, i)
        inner = a + thickness * n
        v = np.array([
            a, b, b_d, a_d,
            _meet([n, m_a, top_n], [inner, a, a]),
            _meet([n, m_b, top_n], [inner, b, a]),
            _meet([n, m_b, bottom_n], [inner, b, a_d]),
            _meet([n, m_a, bottom_n], [inner, a, a_d]),
        ])
        faces = tuple(_outward(v, f) for f in _FACES)
        boards.append(Board(f"{frame_id}-{k + 1}", frame, k + 1, v, faces))
    return boards


def _outward(v: np.ndarray, face: tuple[int, ...]) -> tuple[int, ...]:
    """The face's corners ordered counter-clockwise as seen from outside the solid."""
    q = v[list(face)]
    n = _cross(q[1] - q[0], q[2] - q[0]) + _cross(q[2] - q[0], q[3] - q[0])
    return face if n @ (q.mean(axis=0) - v.mean(axis=0)) > 0 else tuple(reversed(face))


def folded_corners(quads: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """For quads (F, 4, 3) in metres, counter-clockwise seen from outside the sphere about
    ``centre``: which corners (F, 4) turn inwards (a folded quad, a dart), where no
    frame can have true mitres."""
    q = np.asarray(quads, dtype=float)
    out = q.mean(axis=1) - centre
    turns = [dot(np.cross(q[:, (k + 1) % 4] - q[:, k], q[:, k - 1] - q[:, k]), out)
             for k in range(4)]
    return np.stack(turns, axis=1) <= 0


def frame_id(f: int, count: int) -> str:
    """The id of frame ``f`` (0-based) of ``count``: ``F<f + 1>``, zero-padded to the
    digits of ``count`` (``F007`` of 322), as every file and the cut list name it."""
    return f"F{f + 1:0{len(str(max(count, 1)))}d}"


def all_boards(positions: np.ndarray, faces: np.ndarray, centre: np.ndarray, depth: float,
               thickness: float) -> list[Board]:
    """Every board of every frame (faces (F, 4) index ``positions`` (N, 3), metres); the
    frames are numbered in face order and the ids read ``F<frame>-<side>``. A folded
    quad is refused (ValueError naming its frame): its boards would cross; so are boards
    too thick for a frame or too deep for the sphere."""
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 4)
    folded = folded_corners(positions[faces], centre)
    out = []
    tightest = (math.inf, "")  # the smallest thickness (m) that no longer fits, and where
    for f, face in enumerate(faces):
        fid = frame_id(f, len(faces))
        if folded[f].any():
            k = int(np.argmax(folded[f]))
            raise ValueError(f"frame {fid}: its quad is folded (corner {k + 1} turns "
                             f"inwards), so its boards would cross; let the mesh settle or "
                             f"regrow it (zora info shows folded_quads)")
        boards = frame_boards(positions[face], centre, depth, thickness, f, fid)
        fits = _thickness_limit(boards, depth, thickness, fid)
        if fits < tightest[0]:
            tightest = (fits, fid)
        out.extend(boards)
    if thickness >= tightest[0]:
        fits, fid = tightest
        raise ValueError(f"frame {fid}: boards {thickness:g} m thick do not fit it (their "
                         f"mitres cross); at most {math.floor(fits * 1000) / 1000:.3f} m "
                         f"fits every frame, set mesher.board_thickness smaller")
    return out


def _signed_lengths(board: Board) -> tuple[float, float, float, float]:
    """The outer and inner lengths (m) of a board's top and bottom arrises, the inner
    ones and the outer bottom signed along the outer top: negative where the end cuts
    have crossed (or the board reaches past the sphere's centre)."""
    v = board.vertices
    top = v[1] - v[0]
    length = float(np.linalg.norm(top))
    u = top / length
    return length, float((v[5] - v[4]) @ u), float((v[2] - v[3]) @ u), float((v[6] - v[7]) @ u)


def _thickness_limit(boards: list[Board], depth: float, thickness: float, fid: str) -> float:
    """The thickness (m) at which a frame's end cuts meet (its boards turn inside out
    past it; inf if never). The inner lengths are linear in the thickness, so one
    frame's boards give it. Boards too deep for the sphere are refused (ValueError)."""
    limit = math.inf
    for b in boards:
        lt, it, lb, ib = _signed_lengths(b)
        if lb <= 0.0:
            raise ValueError(f"frame {fid}: boards {depth:g} m deep reach past the "
                             f"sphere's centre; make mesher.board_depth smaller")
        for outer, inner in ((lt, it), (lb, ib)):
            slope = (inner - outer) / thickness
            if slope < 0.0:
                limit = min(limit, outer / -slope)
    return limit


def board_notes(thickness: float, depth: float, edge_length: float,
                radius: float) -> list[str]:
    """Before a run: boards that cannot fit frames of ``edge_length`` (m) on a sphere of
    ``radius`` (m), ``thickness`` and ``depth`` in metres. A square frame's mitres meet
    at half its side, a crooked one's sooner; ``all_boards`` finds the exact limit."""
    out = []
    if thickness >= edge_length / 2:
        out.append(f"mesher.board_thickness {thickness:g} m is half the edge length "
                   f"({edge_length:g} m) or more: no frame's boards fit (their mitres "
                   f"cross), and the board exports will refuse them")
    if depth >= radius:
        out.append(f"mesher.board_depth {depth:g} m reaches the sphere's centre (radius "
                   f"{radius:g} m): no board fits, and the board exports will refuse them")
    return out
