"""The QuadMesher model: the scene component and the ``quadmesher()`` factory."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

import zora
from zora.apps.quadmesher.boards import board_notes
from zora.apps.quadmesher.mesher import QuadMesher
from zora.apps.quadmesher.quadshape import QuadShape
from zora.apps.quadmesher.scene import from_dict as scene_from_dict
from zora.apps.quadmesher.startturn import added_turn
from zora.apps.quadmesher.topology import cube, rhombic_dodecahedron

START_EDGES = 2.5  # the start's radius, at most, in target edge lengths
#: the diagonals' stiffness (N/m) by growth (its keys are the growths there are). A mesh
#: grown by strips has few nodes without four faces and corners near square, and its
#: edges even out better with softer diagonals: over 23 runs (the shipped scenes at
#: 0.35-0.55 m, ten generated) 30 N/m gave mean edge CV 0.117 and 5.4 degrees, 60 N/m
#: 0.127 and 4.6, 20 N/m 0.114 and 6.2.
#: Later, with the chains chosen once the planes have drawn the rows, both stiffer: edges
#: at 80 N/m and diagonals at 35, with a split a join undid not made again
#: (``split_undo_time``), met every target in 158 of 240 runs (33 scenes and 27
#: neighbouring settings, the start turned 0, 15, 30 and 45 degrees) against 138 at 60
#: and 30 (154 without the memory of undone splits), mean CV 0.115 against 0.118, mean
#: angle 5.05 degrees either way, 10.1 nodes without four faces against 11.3; the
#: built-in pavilion alone comes out a little less even (0.4 m: CV 0.125 and 5.7
#: degrees against 0.123 and 5.3, its strips one fewer); with the splits judged against
#: the mesh's own mean edge (``split_against_mesh``) 156, worst CV 0.141 against 0.171.
#: Edges at 90 N/m and more folded a quad at an opening's corner in 1 run of 60.
DIAGONAL_STIFFNESS = {"strips": 35.0, "nodes": 60.0}
#: the edges' stiffness (N/m) by growth (see DIAGONAL_STIFFNESS)
EDGE_STIFFNESS = {"strips": 80.0, "nodes": 60.0}


class Scene(zora.Component, type_name="quadmesher.Scene"):
    """The scene the mesh grows in, kept in the model (and its files) as JSON."""

    renderer = "zora.apps.quadmesher.view:SceneRenderer"  # how zora view draws it

    spec = zora.Property("str", "{}", doc="the scene in the JSON scene format")

    def __init__(self, spec: str = "{}", name: str | None = None, **props: Any) -> None:
        super().__init__(name or "scene", spec=spec, **props)

    def notes(self) -> list[str]:
        """Advice on the scene for the mesher's edge length (see ``scene.Scene.notes``),
        on boards that cannot fit its frames (``boards.board_notes``); once the mesh has
        settled, the frames with a corner far off square (``metrics.off_square_frames``)."""
        mesher = self.model.find("mesher") if self.model is not None else None
        if mesher is None:
            return scene_from_dict(json.loads(self.spec)).notes()
        scene = mesher.scene()
        out = scene.notes(mesher.edge_length)
        out += board_notes(mesher.board_thickness, mesher.board_depth, mesher.edge_length,
                           scene.radius)
        if mesher.placed_turn:
            out.append(f"place_corners turned the start {mesher.placed_turn:+.0f} degrees "
                       f"about the vertical, so that the mesh's eight valence-3 nodes "
                       f"(the start's corners) grow off the openings "
                       f"(--set place_corners=off keeps start_turn)")
        if mesher.settled():
            from zora.apps.quadmesher.metrics import OFF_SQUARE_NOTE, off_square_frames

            frames = off_square_frames(mesher)
            if frames:
                named = ", ".join(f"{fid} ({dev:.0f})" for fid, dev in frames[:5])
                more = f" and {len(frames) - 5} more" if len(frames) > 5 else ""
                out.append(f"{len(frames)} frame{'s' if len(frames) > 1 else ''} with a "
                           f"corner over {OFF_SQUARE_NOTE:.0f} degrees off square: "
                           f"{named}{more}; their boards meet nearly in line. "
                           f"quadmesher(place_corners='always') (--set "
                           f"place_corners=always) or another start_turn may square them "
                           f"(README: the frames' worst corner)")
        return out


def quadmesher(scene: str = "", edge_length: float | None = None, seed: int = 0,
               dt: float = 0.01,
               start_radius: float = 1.0, start_edges: float = START_EDGES,
               growth: str = "strips", start_turn: float = 0.0,
               place_corners: str = "auto") -> zora.Model:
    """The QuadMesher pavilion: a quad mesh grows on a sphere and aligns with floor and
    windows.

    Args:
        scene: a scene file (JSON); empty for the built-in pavilion.
        edge_length: target edge length (m), radius/50 .. radius; None keeps the scene's.
        seed: seed of the model's random generator.
        dt: time step (s).
        start_radius: radius of the start (the cut cube or the rhombic dodecahedron,
            by ``growth``) (m), at most.
        start_edges: the start's radius at most this many target edge lengths: a start
            far coarser than the target collapses (``QuadMesher.working_edge_length``).
        growth: "strips" (the default) starts from a cube, each side cut in four, and
            refines by whole strips of quads; "nodes" starts from the rhombic
            dodecahedron and splits single nodes, as in the paper
            (``QuadMesher.growth``).
        start_turn: the start turned about the vertical (degrees, -180..180). The
            rules are chaotic, and another turn gives another mesh of the same scene:
            a sweep over a few (``zora sweep quadmesher --vary start_turn=0,15,30,45``)
            finds one that meets the targets more often than one run does (with
            ``place_corners`` "auto", turns whose corners land badly start alike).
        place_corners: where the mesh's eight valence-3 nodes go (the start's nodes of
            three faces, at a cube's corners with either growth; one at an opening
            leaves a frame with a corner far off square). "auto" (the default): if at
            ``start_turn`` one of the four upper ones lies inside an opening or within
            an edge length of its side, the start turns instead to where they lie
            farthest from the openings (``startturn.corner_turn``); "always": turned
            so, ``start_turn`` adding to that turn; "off": ``start_turn`` as given. The
            turn added is kept as the mesher's ``placed_turn``.
    """
    from zora.apps.quadmesher.scene import check_edge_length, pavilion, read

    sc = read(scene) if scene else pavilion()
    if edge_length is not None:
        check_edge_length(edge_length, sc.radius)
        sc.edge_length = edge_length
    model = zora.Model("quadmesher", dt=dt, seed=seed, tolerance=1e-5)
    model.add(Scene(sc.to_json()))
    # the start's edges are about its radius long: a start far coarser than the target
    # pulls the mesh together until it collapses (see QuadMesher.working_edge_length)
    if not 0 < start_edges <= 1000:
        raise ValueError("start_edges must lie in 0..1000")
    start = min(start_radius, sc.radius, start_edges * sc.edge_length)
    if growth not in DIAGONAL_STIFFNESS:
        raise ValueError(f"growth must be one of {', '.join(DIAGONAL_STIFFNESS)}, "
                         f"not {growth!r}")
    if not -180.0 <= start_turn <= 180.0:  # NaN too
        raise ValueError(f"start_turn must lie in -180..180 degrees, not {start_turn}")
    points, faces = cube(start) if growth == "strips" else rhombic_dodecahedron(start)
    placed = added_turn(sc, start_turn, place_corners)
    start_turn += placed
    if start_turn:
        turn = math.radians(start_turn)
        c, s = math.cos(turn), math.sin(turn)
        points = points @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    mesher = model.add(QuadMesher(radius=start, target_radius=sc.radius, growth=growth,
                                  edge_length=sc.edge_length, faces=np.array(faces)))
    mesher.set_property("placed_turn", placed)
    centre = mesher.add(zora.Particle(position=sc.centre, fixed=True, name="centre"))
    nodes = mesher.add(zora.ParticleGroup("nodes", positions=points + sc.centre))
    mesher.add(zora.Spring(nodes, centre, stiffness=2000.0, damping=5.0, rest_length=start,
                           name="radial"))
    mesher.add(zora.SpringGroup("edges", nodes, pairs=np.zeros((0, 2)),
                                stiffness=EDGE_STIFFNESS[growth], damping=1.0))
    mesher.add(zora.SpringGroup("diagonals", nodes, pairs=np.zeros((0, 2)),
                                stiffness=DIAGONAL_STIFFNESS[growth], damping=0.5))
    mesher.add(QuadShape())
    mesher.add(zora.ViscousDrag(nodes, coefficient=2.0, name="drag"))
    mesher.rebuild_springs()
    return model
