"""The pavilion's scene: a sphere, a floor and window openings, from JSON or built in.

JSON keys (anything else is rejected)::

    {"radius": 2.0,              # sphere radius (m), required
     "centre": [0, 0, 1.0],      # sphere centre (m), required
     "floor_z": 0.0,             # height of the floor plane (m), required
     "edge_length": 0.4,         # target edge length of the mesh (m), optional
     "openings": [[[x, y, z], [x, y, z], [x, y, z], [x, y, z]], ...]}   # optional

Each opening is four corners in order around it; they are projected onto the sphere
along rays from the centre, must lie above the floor, and openings must not overlap.
Each opening makes a four-sided pyramid from its corners to the centre; its side planes
and the floor are the "magnetic planes" the mesh aligns with.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from zora.core.errors import ZoraError
from zora.io.jsonread import read_json
from zora.physics.numerics import dot, norm


class SceneError(ZoraError, ValueError):
    """A scene file that cannot be used (file, place, reason)."""


class Gap(NamedTuple):
    """A gap the mesh crosses with whole edges: between openings ``i`` and ``j``, or
    from opening ``i`` down to the floor line (``j`` None); ``edges`` its width in edge
    lengths, ``ends`` (2, 3) its two ends on the sphere (m)."""

    i: int
    j: int | None
    edges: float
    ends: np.ndarray


@dataclass
class Scene:
    radius: float
    centre: np.ndarray
    floor_z: float
    edge_length: float = 0.4  # the file's suggestion; the model's is QuadMesher.edge_length
    openings: list[np.ndarray] = field(default_factory=list)  # (4, 3) corners on the sphere

    def to_json(self) -> str:
        return json.dumps({"radius": self.radius, "centre": self.centre.tolist(),
                           "floor_z": self.floor_z, "edge_length": self.edge_length,
                           "openings": [o.tolist() for o in self.openings]})

    def notes(self, edge_length: float | None = None) -> list[str]:
        """Advice on the scene at ``edge_length`` (m, the scene's own if None): where it is
        not of the kind the mesher's targets are for (``kind_notes``), then where a gap
        fits no whole number of quads (``misfit_notes``)."""
        return self.kind_notes(edge_length) + self.misfit_notes(edge_length)

    def kind_notes(self, edge_length: float | None = None) -> list[str]:
        """Where the scene is not of the documented kind, at ``edge_length`` (m, the
        scene's own if None): one line per opening whose shortest side (along the
        sphere) is under two edge lengths: it gets one or two mesh edges, and its frames
        come out irregular; and one per pair of openings less than an edge length apart,
        and one per opening less than an edge length above the floor line (along the
        sphere): no row of quads fits between them, so their chains can share a node
        that then lies on neither plane (a generated scene with two windows 0.75 edges
        apart left one side unfollowed, one with a window 0.6 edges above the floor that
        window's lowest side)."""
        h = self.edge_length if edge_length is None else edge_length
        out = []
        gaps = [g for g in self.gaps(h) if g.edges < 1.0]
        for i, j, gap, _ in (g for g in gaps if g.j is not None):
            out.append(f"openings[{i}] and openings[{j}]: {math.floor(gap * 10) / 10:.1f} "
                       f"edge lengths apart; under 1, no row of quads fits between "
                       f"them and a side may not be followed (move them apart or use "
                       f"shorter edges)")
        for k, _, gap, _ in (g for g in gaps if g.j is None):
            out.append(f"openings[{k}]: {math.floor(gap * 10) / 10:.1f} edge lengths "
                       f"above the floor line; under 1, no row of quads fits between "
                       f"them and a side or the floor may not be followed (raise the "
                       f"opening or use shorter edges)")
        small = {}  # opening: its shortest side (edge lengths), for those under 2
        for k, corners in enumerate(self.openings):
            a = corners - self.centre
            b = np.roll(corners, -1, axis=0) - self.centre
            cos = (a * b).sum(axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
            edges = self.radius * np.arccos(np.clip(cos, -1, 1)) / h
            if edges.min() < 2.0:
                small[k] = math.floor(edges.min() * 10) / 10
        if len(small) == 1:
            (k, shortest), = small.items()
            out.append(f"openings[{k}]: shortest side {shortest:.1f} edge lengths; under 2, "
                       f"its frames come out irregular (a larger opening or shorter "
                       f"edges frame it better)")
        elif small:  # one note for them all
            names = [f"openings[{k}]" for k in small]
            low, high = min(small.values()), max(small.values())
            sides = f"{low:.1f}" if low == high else f"{low:.1f}-{high:.1f}"
            out.append(f"{', '.join(names[:-1])} and {names[-1]}: shortest sides {sides} "
                       f"edge lengths; under 2, their frames come out irregular (larger "
                       f"openings or shorter edges frame them better)")
        return out

    def misfit_notes(self, edge_length: float | None = None) -> list[str]:
        """One line per gap between two openings, or between an opening and the floor
        line, that no whole number of quads fits to within ``MISFIT`` (``misfit``), at
        ``edge_length`` (m, the scene's own if None): the quads across it come out that
        much too wide or too narrow, and the mesh's edges less even."""
        h = self.edge_length if edge_length is None else edge_length
        out = []
        for i, j, gap, _ in self.misfits(h):
            n = math.floor(gap)
            fits = f"{n} or {n + 1} edge lengths, {n * h:.2f} or {(n + 1) * h:.2f} m"
            if j is not None:
                out.append(f"openings[{i}] and openings[{j}]: {gap:.2f} edge lengths apart; "
                           f"no whole number of quads fits between them "
                           f"({_misfit_text(gap)}), so the mesh's edges come out less even "
                           f"(a gap of {fits}, fits)")
            else:
                out.append(f"openings[{i}]: {gap:.2f} edge lengths above the floor line; "
                           f"no whole number of rows of quads fits below it "
                           f"({_misfit_text(gap)}), so the mesh's edges come out less even "
                           f"(a sill {fits} up, fits)")
        return out

    def misfits(self, edge_length: float | None = None) -> list[Gap]:
        """The gaps (``gaps``) at ``edge_length`` (m, the scene's own if None) of at
        least one edge length that no whole number of quads fits to within ``MISFIT``."""
        return [g for g in self.gaps(edge_length) if g.edges >= 1.0 and
                misfit(g.edges) >= MISFIT]

    def gaps(self, edge_length: float | None = None) -> list[Gap]:
        """Every gap the mesh crosses between two lines, in edge lengths at
        ``edge_length`` (m, the scene's own if None): between every two openings'
        outlines at their nearest, then from each opening's lowest point down to the
        floor line along the sphere."""
        h = self.edge_length if edge_length is None else edge_length
        return [Gap(i, j, metres / h, ends) for i, j, metres, ends in self._gaps_m()]

    def _gaps_m(self) -> list[tuple[int, int | None, float, np.ndarray]]:
        """``gaps`` in metres, measured once per scene geometry (a model's metrics ask
        for them at every record: 23 ms on a six-window scene)."""
        key = (self.radius, self.floor_z, self.centre.tobytes(),
               tuple(o.tobytes() for o in self.openings))
        cached = self.__dict__.get("_gaps_cache")
        if cached is not None and cached[0] == key:
            return cached[1]
        outlines = [_outline(corners) for corners in self.openings]
        out: list[tuple[int, int | None, float, np.ndarray]] = []
        for i, j in itertools.combinations(range(len(outlines)), 2):
            dist = np.linalg.norm(outlines[i][:, None] - outlines[j][None], axis=2)
            a, b = np.unravel_index(int(np.argmin(dist)), dist.shape)
            ends = np.stack([outlines[i][a], outlines[j][b]])
            out.append((i, j, float(dist[a, b]), self._on_sphere(ends)))
        floor = math.asin(np.clip((self.floor_z - self.centre[2]) / self.radius, -1, 1))
        for k, outline in enumerate(outlines):
            ray = outline - self.centre
            up = np.arcsin(np.clip(ray[:, 2] / np.linalg.norm(ray, axis=1), -1, 1))
            low = int(np.argmin(up))
            across = ray[low, :2] / max(float(np.linalg.norm(ray[low, :2])), 1e-12)
            below = self.centre + self.radius * np.array([math.cos(floor) * across[0],
                                                          math.cos(floor) * across[1],
                                                          math.sin(floor)])
            out.append((k, None, self.radius * float(up[low] - floor),
                        self._on_sphere(np.stack([outline[low], below]))))
        self.__dict__["_gaps_cache"] = (key, out)
        return out

    def _on_sphere(self, points: np.ndarray) -> np.ndarray:
        """``points`` (N, 3) moved along their rays from the centre onto the sphere."""
        ray = points - self.centre
        return self.centre + ray * (self.radius / np.linalg.norm(ray, axis=1))[:, None]

    def planes(self) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray | None]]:
        """(name, point, unit normal, arc ends or None) of every magnetic plane. A side plane
        of an opening holds the centre and two adjacent corners; its arc ends are those
        corners (it acts only near the arc between them). The floor acts all round."""
        out = [("floor", np.array([0.0, 0.0, self.floor_z]), np.array([0.0, 0.0, 1.0]), None)]
        for k, corners in enumerate(self.openings):
            for m in range(4):
                a, b = corners[m], corners[(m + 1) % 4]
                n = np.cross(a - self.centre, b - self.centre)
                out.append((f"opening{k}.{m}", self.centre.copy(), n / norm(n),
                            np.stack([a, b])))
        return out


#: a gap that no whole number of quads fits this closely (a fraction of their width) is
#: noted: over 184 runs of the documented kind (docs/quadmesher-notes.md), the scenes
#: without such a gap met every target in 98 % of the runs, those with one in 50 % (80
#: held-out runs: 91 % and 71 %)
MISFIT = 0.2


def misfit(gap: float) -> float:
    """How far (a fraction) the nearer of the two whole numbers of quads across a gap
    ``gap`` edge lengths wide (at least 1) is from quads of one edge length: 0.3 for 1.4
    (one quad 40 % too wide, two 30 % too narrow). A gap under one edge length fits none
    (``Scene.kind_notes`` says so): a ValueError."""
    if not gap >= 1.0:
        raise ValueError(f"misfit: a gap of {gap} edge lengths is under one")
    n = math.floor(gap)
    return min(gap / n - 1.0, 1.0 - gap / (n + 1))


def _misfit_text(gap: float) -> str:
    """'1 edge across is 40 % too long, 2 are 30 % too short' for a gap of 1.4."""
    n = math.floor(gap)
    return (f"{n} edge{'' if n == 1 else 's'} across {'is' if n == 1 else 'are'} "
            f"{(gap / n - 1) * 100:.0f} % too long, {n + 1} are "
            f"{(1 - gap / (n + 1)) * 100:.0f} % too short")


def inside_opening(rays: np.ndarray, corners: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Which of ``rays`` (N, 3), directions from ``centre``, point into the opening with
    ``corners`` (4, 3) (m): to the inner side of all four side planes (each through the
    centre and two adjacent corners)."""
    inside = np.ones(len(rays), dtype=bool)
    mid = corners.mean(axis=0) - centre
    for m in range(4):
        a, b = corners[m] - centre, corners[(m + 1) % 4] - centre
        n = np.cross(a, b)
        n *= np.sign(n @ mid)
        inside &= rays @ n > 0
    return inside


#: how far (degrees, seen from the centre) an opening's corners may lie from its middle
MAX_OPENING_DEG = 60.0


def _outline(corners: np.ndarray, per_side: int = 40) -> np.ndarray:
    """Points along an opening's four sides (straight between its corners), (4 n, 3)."""
    t = np.linspace(0.0, 1.0, per_side, endpoint=False)[:, None]
    ends = np.roll(corners, -1, axis=0)
    return np.vstack([a + t * (b - a) for a, b in zip(corners, ends, strict=True)])


def check_edge_length(edge_length: float, radius: float) -> None:
    """Refuse an edge length (m) outside radius/50..radius for a sphere of ``radius`` (m):
    the one rule, for scene files, the factory and the mesher's property."""
    if not radius / 50 <= edge_length <= radius:
        raise ValueError(f"edge_length must lie in {radius / 50:g}..{radius:g} m "
                         f"(radius/50..radius), not {edge_length:g}")


def _vec(value: Any, n: int, where: str, path: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise SceneError(f"{path}: {where}: expected {n} numbers") from None
    if arr.shape != (n,) or not np.isfinite(arr).all():
        raise SceneError(f"{path}: {where}: expected {n} finite numbers")
    return arr


def _num(value: Any, where: str, path: str, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or \
            not math.isfinite(value) or not low <= value <= high:
        raise SceneError(f"{path}: {where}: expected a number in {low}..{high}, got {value!r}")
    return float(value)


def _angles(corners: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The opening's centre direction and its corners' angles around it."""
    dirs = corners - centre
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    mid = dirs.mean(axis=0)
    mid /= norm(mid)
    u = np.cross(mid, [0.0, 0.0, 1.0] if abs(mid[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= norm(u)
    v = np.cross(mid, u)
    return mid, np.array([math.atan2(y, x) for x, y in zip(dot(dirs, u).tolist(),
                                                          dot(dirs, v).tolist(), strict=True)])


def from_dict(data: Any, path: str = "<scene>") -> Scene:
    """Build and check a scene from the JSON structure."""
    if not isinstance(data, dict):
        raise SceneError(f"{path}: expected a JSON object")
    allowed = {"radius", "centre", "floor_z", "edge_length", "openings"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise SceneError(f"{path}: unknown key {unknown[0]!r} (allowed: "
                         f"{', '.join(sorted(allowed))})")
    for key in ("radius", "centre", "floor_z"):
        if key not in data:
            raise SceneError(f"{path}: {key!r} is required")
    radius = _num(data["radius"], "radius", path, 0.2, 100.0)
    centre = _vec(data["centre"], 3, "centre", path)
    floor_z = _num(data["floor_z"], "floor_z", path, -1e6, 1e6)
    if not centre[2] - radius < floor_z < centre[2] + radius:
        raise SceneError(f"{path}: floor_z: the floor must cut the sphere")
    edge = _num(data.get("edge_length", 0.4), "edge_length", path, radius / 50, radius)
    openings = []
    raw = data.get("openings", [])
    if not isinstance(raw, list):
        raise SceneError(f"{path}: openings: expected a list")
    for k, corners in enumerate(raw):
        if not isinstance(corners, list) or len(corners) != 4:
            raise SceneError(f"{path}: openings[{k}]: expected four corners")
        pts = np.stack([_vec(c, 3, f"openings[{k}][{m}]", path) for m, c in enumerate(corners)])
        rays = pts - centre
        lengths = np.linalg.norm(rays, axis=1)
        if (lengths < 1e-9).any():
            raise SceneError(f"{path}: openings[{k}]: a corner sits at the centre")
        on_sphere = centre + rays / lengths[:, None] * radius
        if (on_sphere[:, 2] <= floor_z).any():
            raise SceneError(f"{path}: openings[{k}]: corners must lie above the floor")
        mid, ang = _angles(on_sphere, centre)
        spread = max(math.degrees(math.acos(np.clip(dot((q - centre) / radius, mid), -1, 1)))
                     for q in on_sphere)
        if spread >= MAX_OPENING_DEG:
            raise SceneError(f"{path}: openings[{k}]: reaches {spread:.0f} degrees from its "
                             f"middle, seen from the centre; an opening must stay within "
                             f"{MAX_OPENING_DEG:.0f} (well inside half the sphere)")
        turns = np.diff(np.unwrap(np.append(ang, ang[0])))
        if not (np.all(turns > 0) or np.all(turns < 0)):
            raise SceneError(f"{path}: openings[{k}]: corners must be given in order around "
                             f"the opening")
        openings.append(on_sphere)
    for k, a in enumerate(openings):
        for j in range(k):
            b = openings[j]
            ma, _ = _angles(a, centre)
            mb, _ = _angles(b, centre)
            ra = max(math.acos(np.clip(dot((p - centre) / radius, ma), -1, 1)) for p in a)
            rb = max(math.acos(np.clip(dot((p - centre) / radius, mb), -1, 1)) for p in b)
            if math.acos(np.clip(dot(ma, mb), -1, 1)) < ra + rb:
                raise SceneError(f"{path}: openings[{k}]: overlaps openings[{j}]")
    return Scene(radius, centre, floor_z, edge, openings)


def read(path: str | os.PathLike[str]) -> Scene:
    """A scene file (JSON)."""
    return from_dict(read_json(path, SceneError), str(path))


def window(centre: np.ndarray, azimuth: float, elevation: float, width: float,
            height: float, radius: float) -> list[list[float]]:
    """Four corners of a window seen from the centre (angles in degrees)."""
    out = []
    for da, de in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        az = math.radians(azimuth + da * width / 2)
        el = math.radians(elevation + de * height / 2)
        out.append((centre + radius * np.array([math.cos(el) * math.cos(az),
                                                math.cos(el) * math.sin(az),
                                                math.sin(el)])).tolist())
    return out


def windows_spec(radius: float, centre: np.ndarray, edge_length: float,
                 windows: list[tuple[float, float, float, float]],
                 floor_z: float = 0.0) -> dict:
    """A scene file's content (metres) with windows given as (azimuth, elevation, width,
    height) in degrees seen from the centre (see ``window``)."""
    return {"radius": radius, "centre": np.asarray(centre, dtype=float).tolist(),
            "floor_z": floor_z, "edge_length": edge_length,
            "openings": [window(centre, *w, radius) for w in windows]}


def pavilion() -> Scene:
    """The built-in trade-fair pavilion: a 2 m sphere 3 m high (centre 1 m above the
    floor), one large opening and four smaller ones, placed asymmetrically."""
    windows = [(-90, 3, 46, 40),  # the large one, 0.4 m above the floor
               (20, 20, 22, 20), (75, 5, 18, 24), (150, 30, 24, 18), (215, 0, 20, 20)]
    return from_dict(windows_spec(2.0, np.array([0.0, 0.0, 1.0]), 0.4, windows), "pavilion")
