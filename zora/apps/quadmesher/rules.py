"""The shape grammar's rules as the mesher applies them (a part of ``QuadMesher``).

Every ``check_every`` seconds ``_edit_topology`` straightens the anchored chains' steps,
collapses quads deformed beyond ``join_ratio``, removes doublets, regularises (collapses
small quads and turns edges that leave fewer irregular nodes, moves and cancels 3-5
pairs) and splits the most stretched nodes (once the planes are on, stretched against
the mesh's own mean edge if that is longer than the target; with
``split_beside_chains`` off, none stretched along an anchored chain next to it; none in
the window's last ``split_stop`` seconds; none whose split a join undid,
``undone.py``), never editing two neighbours, a held node or an anchored chain's edges
in one pass. Until the planes switch on, a mesh with ``growth`` "strips" refines by
cutting whole strips of quads instead, with no joins while the sphere grows. The edits
themselves are ``topology.py``'s.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from zora.apps.quadmesher.crossings import count_cost, strip_crossings
from zora.apps.quadmesher.dipoles import DipoleSearch
from zora.apps.quadmesher.topology import positions_in
from zora.physics.numerics import dot, norm
from zora.physics.world import HELD


class GrammarRules:
    """The QuadMesher's topology rules (mixed into ``QuadMesher``)."""

    def _edit_topology(self) -> bool:
        mesh = self.mesh
        world = self.model.world
        pos = world.bodies.col("pos")
        target = self._values["edge_length"]
        changed = False
        held = self._held_nodes()  # a node in the user's hand is not edited
        undo = self._values["split_undo_time"]
        self.undone_splits.expire(self.model.time, undo)
        if len(self._anchor_nodes) and self._values["straighten_steps"]:
            changed |= self._straighten_steps(held)
        by_strips = self._values["growth"] == "strips" and not self.planes_on()
        if not by_strips:  # no joins until the planes are on: see _split_strips
            changed |= self._join_deformed(pos, held)
        changed |= self._remove_doublets(held)
        changed |= self._regularise(pos, target, held)
        if by_strips:
            return self._split_strips(pos, target, held) | changed
        if self.edit_time_left() < self._values["split_stop"]:
            return changed  # the window closes with joins: see QuadMesher.split_stop
        # splits: the most stretched nodes first, not two neighbours in one check
        ids = np.array(mesh.nodes(), dtype=np.int64)
        rows = self.nodes.rows_of(ids)
        edges = mesh.edges()
        er = self.nodes.rows_of(edges)
        length = np.linalg.norm(pos[er[:, 1]] - pos[er[:, 0]], axis=1)
        ei = positions_in(ids, edges)
        total = np.bincount(ei.ravel(), weights=np.repeat(length, 2), minlength=len(ids))
        count = np.bincount(ei.ravel(), minlength=len(ids))
        mean = total / np.maximum(count, 1)
        # see QuadMesher.split_against_mesh
        against = max(target, float(length.mean())) \
            if self._values["split_against_mesh"] and self.planes_on() else target
        candidates = np.flatnonzero(mean > self._values["split_ratio"] * against)
        anchored = set(self._anchor_nodes.tolist())
        blocked = anchored | held
        beside = self._values["split_beside_chains"]
        unsplit = self.undone_splits.marked if undo > 0 else {}
        for k in candidates[np.argsort(-mean[candidates], kind="stable")].tolist():
            v = int(ids[k])
            if v in blocked or v in unsplit or mesh.valence(v) < 4:
                continue
            _, nbrs = mesh.fan(v)
            offsets = self._tangent_offsets(rows[k], nbrs)
            pull = _main_direction(*offsets[1:])  # where the node is stretched most
            if not beside and self._along_a_chain(v, nbrs, pull, anchored):
                continue  # see QuadMesher.split_beside_chains
            blocked.add(v)
            blocked.update(nbrs)
            self._split(v, rows[k], nbrs, offsets, pull)
            changed = True
        return changed

    def _split_strips(self, pos: np.ndarray, target: float, held: set[int]) -> bool:
        """Cut stretched strips of quads in two along their length
        (``QuadMesh.split_strip``): the mesh refines and no node gains or loses a face.
        A strip's width is the mean length of the edges it crosses (its rungs); its
        family is the strips that do not cross it (on a cut cube, the strips parallel
        to it). A family of k strips, w wide on average, gains a strip while that
        brings it nearer the target edge length (w k / (k + 1) nearer than w), so the
        mesh is as fine as the target at every size (a strip judged by its own width
        made the 0.1 m pavilion 1.11 times too fine); at full size, with
        ``strips_to_mean_edge``, in a check where no family gains one, a strip is cut
        still while that brings the mesh's mean edge nearer the target
        (``_cut_to_mean_edge``). In one check the widest strips go first, at most an
        eighth of a family (one at least), never two side by side.

        Why strips: a node split leaves two nodes of three faces and two of five, and
        the collapses and turns that should cancel them leave many (the paper's growth
        from the rhombic dodecahedron settled with 26-53 on the shipped scenes). Those
        nodes, not the relaxation, held the edge CV and the corner angles back: a cube
        cut into strips keeps its eight corners as the only nodes without four faces,
        and its quads can be near squares (the rhombic dodecahedron's four families of
        strips keep its 70/110 degree rhombi). The joins wait for the planes for the
        same reason."""
        mesh = self.mesh
        strips = mesh.strips()
        if not strips:
            return False
        rungs = np.array([f[:2] for st in strips for _, f in st], dtype=np.int64)
        rr = self.nodes.rows_of(rungs)
        length = np.linalg.norm(pos[rr[:, 1]] - pos[rr[:, 0]], axis=1)
        sizes = np.array([len(st) for st in strips])
        # two strips cross where they share a face; each face lies on two strips
        on: dict[int, list[int]] = {}
        for k, st in enumerate(strips):
            for fid, _ in st:
                on.setdefault(fid, []).append(k)
        crossing = [{j for fid, _ in st for j in on[fid]} for st in strips]
        total = np.add.reduceat(length, np.concatenate([[0], np.cumsum(sizes)[:-1]]))
        cut: dict[int, set[int]] = {}  # strip -> its nodes
        # see QuadMesher.strips_to_mean_edge: each edge is the rung of one strip
        whole = self._values["strips_to_mean_edge"] and self._values["full_size_at"] >= 0
        widest = np.argsort(-total / sizes, kind="stable").tolist()
        for k in widest:
            family = [j for j in range(len(strips)) if j not in crossing[k]] + [k]
            count = len(family)
            mean = total[family].sum() / sizes[family].sum()  # the family's width
            beside = [j for j in cut if j not in crossing[k]]
            now, then = count + len(beside), count + len(beside) + 1
            if abs(mean * count / then - target) >= abs(mean * count / now - target):
                continue
            nodes = {v for _, f in strips[k] for v in f}
            if nodes & held or len(beside) >= max(1, count // 8) or \
                    any(nodes & cut[j] for j in beside):
                continue
            cut[k] = nodes
        if whole and not cut:  # one strip more, by the mesh's mean edge
            self._cut_to_mean_edge(strips, widest, pos, sizes, float(length.mean()), target,
                                   held, cut)
        world = self.model.world
        centre, radius = self.scene().centre, self._values["radius"]
        for k in cut:
            # an earlier cut may have cut this strip's faces too: trace it again from
            # its first rung, which no cut of another strip touches
            st = mesh.strip(*strips[k][0][1][:2])
            if st is None:
                continue
            ends = self.nodes.rows_of(np.array([f[:2] for _, f in st], dtype=np.int64))
            pos = world.bodies.col("pos")
            vel = world.bodies.col("vel")
            mid = (pos[ends[:, 0]] + pos[ends[:, 1]]) / 2 - centre
            mid = centre + mid * (radius / np.linalg.norm(mid, axis=1))[:, None]
            rows = self.nodes.append(mid, velocities=(vel[ends[:, 0]] + vel[ends[:, 1]]) / 2)
            mesh.split_strip(st, [int(x) for x in self.nodes.keys[rows]])
        return bool(cut)

    def _cut_to_mean_edge(self, strips: list, widest: list[int], pos: np.ndarray,
                          sizes: np.ndarray, edge_now: float, target: float,
                          held: set[int], cut: dict[int, set[int]]) -> None:
        """``strips_to_mean_edge``, in a check where no family gains a strip: cut the
        widest strip still (into ``cut``) if that brings the mesh's mean edge nearer the
        target, its area shared by more faces (judged on the mesh as it is: a cut beside
        a family's cuts was judged on the mean edge before them, and the two together
        made a run 5 % fine). With ``strips_by_lines``, only a strip that brings the
        lines' chain counts nearer their lengths (``crossings.py``), the one that brings
        them nearest: a strip that crosses no line refines only the field between the
        lines, whose chains keep their counts (the built-in at 0.35 m went from CV
        0.104 to 0.125 so, by four cuts crossing none)."""
        faces_now = len(self.mesh.faces)
        after = edge_now * np.sqrt(faces_now / (faces_now + sizes))
        widest = [k for k in widest if abs(after[k] - target) < abs(edge_now - target)]
        if widest and self._values["strips_by_lines"]:
            centroids = [pos[self.nodes.rows_of(np.array([f for _, f in st], dtype=np.int64))]
                         .mean(axis=1) for st in strips]
            crossing = strip_crossings(centroids, self.planes(), self.within_arc)
            lengths = self._plane_cache().lengths / target
            counts = crossing.sum(axis=0)
            now = count_cost(counts, lengths)
            gain = np.array([now - count_cost(counts + x, lengths) for x in crossing])
            # the greatest gain first, the widest among equals
            widest = [k for k in sorted(widest, key=lambda k: -gain[k]) if gain[k] > 0]
        for k in widest:
            nodes = {v for _, f in strips[k] for v in f}
            if not nodes & held:
                cut[k] = nodes
                return

    def _join_deformed(self, pos: np.ndarray, held: set[int]) -> bool:
        """Collapse the quads deformed beyond ``join_ratio`` along their short diagonal,
        on the anchored chains too (the chains are chosen again after every edit; an
        opening's corner node is the one kept, ``_collapse``), not two with a node in
        common in one check."""
        mesh = self.mesh
        changed = False
        blocked: set[int] = set(held)
        corners = self.corner_nodes()
        # a face the loop reaches is untouched, so its nodes are where they are now: the
        # test runs over all faces at once
        fids = sorted(mesh.faces)
        p = pos[self.nodes.rows_of(mesh.face_array())] if fids else np.zeros((0, 4, 3))
        d0, d1 = norm(p[:, 2] - p[:, 0]), norm(p[:, 3] - p[:, 1])
        deformed = np.minimum(d0, d1) < self._values["join_ratio"] * np.maximum(d0, d1)
        for i in np.flatnonzero(deformed).tolist():
            fid = fids[i]
            f = mesh.faces.get(fid)
            if f is None or blocked & set(f):
                continue
            if self._collapse(fid, 0 if d0[i] < d1[i] else 1, pos, corners):
                blocked.update(f)
                changed = True
        return changed

    def _straighten_steps(self, held: set[int]) -> bool:
        """Where an anchored chain x-b-c-y steps from one row of quads to the next (it
        turns at b one way and at c the other) and the plane has pulled the step flat
        (b-c within ``step_riser_angle`` of x-y, either way), turn the step edge b-c into
        x-y: the chain runs straight from x to y, and instead of two quads with a corner
        of nearly 180 degrees (one of them a frame) the step leaves two pairs of valence
        3 and 5 beside it."""
        mesh = self.mesh
        world = self.model.world
        pos = world.bodies.col("pos")
        h_len = self._values["edge_length"]
        flat = math.cos(math.radians(self._values["step_riser_angle"]))
        changed = False
        anchored = self._anchor_nodes
        owner: dict[int, int] = {}
        for v, k in zip(anchored.tolist(), self._anchor_planes.tolist(), strict=True):
            owner[v] = -1 if owner.get(v, k) != k else k  # -1: on two planes' chains
        touched: set[int] = set(held)
        for k in np.unique(self._anchor_planes).tolist():
            chain = anchored[self._anchor_planes == k].tolist()
            if self.planes()[k][3] is None and len(chain) > 3:
                chain = chain + chain[:3]  # the floor line is closed
            for i in range(len(chain) - 3):
                x, b, c, y = chain[i:i + 4]
                if owner.get(b) != k or owner.get(c) != k or touched & {x, b, c, y}:
                    continue
                if not (mesh.has_edge(x, b) and mesh.has_edge(b, c) and mesh.has_edge(c, y)):
                    continue
                if not (mesh.is_corner(x, b, c) and mesh.is_corner(b, c, y)):
                    continue
                # a step the line has flattened: x and y a few edges apart at most (a
                # chain that only zigzags topologically would lose an edge's length)
                rx, rb, rc, ry = self.nodes.rows_of(np.array([x, b, c, y]))
                if norm(pos[rx] - pos[ry]) > self._values["step_reach"] * h_len:
                    continue
                riser, span = pos[rc] - pos[rb], pos[ry] - pos[rx]
                if flat < 1.0 and abs(dot(riser, span)) < flat * norm(riser) * norm(span):
                    continue  # the step edge still crosses the line: at its grid place
                h = mesh.hexagon(b, c)
                if h is None:
                    continue
                for turn in (0, 1):
                    if {h[1 + turn], h[4 + turn]} == {x, y} and \
                            mesh.rotate(b, c, turn) is not None:
                        touched.update(h)
                        changed = True
                        break
        return changed

    def _tangent_offsets(self, row: int, nbrs: list[int]) -> tuple[np.ndarray, ...]:
        """The position (m) of body row ``row``, the offsets of its neighbours ``nbrs``
        in the sphere's tangent plane there, and the plane's unit normal."""
        pos = self.model.world.bodies.col("pos")  # an earlier split may have grown it
        p = pos[row]
        nb = pos[self.nodes.rows_of(np.array(nbrs))] - p
        normal = (p - self.scene().centre) / norm(p - self.scene().centre)
        nb -= np.outer(dot(nb, normal), normal)
        return p, nb, normal

    def _along_a_chain(self, v: int, nbrs: list[int], pull: np.ndarray,
                       anchored: set[int]) -> bool:
        """Whether node v's stretch ``pull`` runs along an anchored chain next to it
        (within 45 degrees of an edge between two anchored nodes, one of them v's
        neighbour): a split then cannot open, the chain's node count holding the row
        beside it at its spacing."""
        pos = self.model.world.bodies.col("pos")
        for n in anchored.intersection(nbrs):
            at = pos[self._row(n)]
            for m in anchored.intersection(self.mesh.neighbours(n)) - {v}:
                d = pos[self._row(m)] - at
                if abs(dot(d, pull)) > math.sqrt(0.5) * norm(d):
                    return True
        return False

    def _split(self, v: int, row: int, nbrs: list[int], offsets: tuple[np.ndarray, ...],
               pull: np.ndarray) -> None:
        """Split node v (body row ``row``) across ``pull``, its most stretched direction;
        ``offsets`` are its ``_tangent_offsets`` to ``nbrs``."""
        world = self.model.world
        mesh = self.mesh
        p, nb, normal = offsets
        k = len(nbrs)
        best, best_score = 0, np.inf
        for i in range(k):
            line = nb[(i + k // 2) % k] - nb[i]
            across = abs(dot(line, pull)) / max(norm(line), 1e-12)
            # the two neighbours on the cut gain a face: good for valence 3, bad otherwise
            gain = sum(-1 if mesh.valence(n) == 3 else 1 for n in (nbrs[i], nbrs[(i + k // 2) % k]))
            score = across + self._values["regularity_weight"] * gain
            if score < best_score - 1e-12:
                best, best_score = i, score
        i = best
        j = (i + k // 2) % k
        side = np.cross(normal, nb[j] - nb[i])
        side /= max(norm(side), 1e-12)
        step = 0.25 * self.working_edge_length() * side
        new_index = self.nodes.append((p + step)[None],
                                      velocities=world.bodies.col("vel")[row][None])
        w = int(self.nodes.keys[new_index[0]])
        pos = world.bodies.col("pos")
        pos[self._row(v)] = p - step
        mesh.split(v, i, w)
        if self.planes_on():  # while the sphere grows, a split may open later: see undone.py
            self.undone_splits.split(v, w, self.model.time)
        # the moved faces are on the w side: make sure w sits on their side
        moved = [f for f in mesh.faces_of(w)]
        others = {x for fid in moved for x in mesh.faces[fid]} - {v, w}
        towards = pos[self.nodes.rows_of(np.array(sorted(others)))].mean(axis=0) - p
        if dot(towards, side) < 0:
            rv, rw = self._row(v), self._row(w)
            pos[[rv, rw]] = pos[[rw, rv]]

    def _regularise(self, pos: np.ndarray, target: float, held: set[int]) -> bool:
        """Collapse small quads whose collapse leaves fewer nodes without four faces
        (two opposite valence-3 nodes between two of valence five or more)."""
        mesh = self.mesh
        changed = False
        blocked: set[int] = set(held)
        corners = self.corner_nodes()

        def irregular(n: int) -> int:
            return abs(4 - n)

        # a collapse changes the valence of its face's nodes only, and those are blocked
        # from then on: the valences of the faces still open are the ones read now, so the
        # faces that could gain are found at once and only those are tried in turn
        fids = sorted(mesh.faces)
        v4 = mesh.valences(mesh.face_array())
        hopeful = np.zeros(len(fids), dtype=bool)
        for k in (0, 1):
            va, vb, vc, vd = (v4[:, (k + m) % 4] for m in range(4))
            gain = (np.abs(va + vc - 6) - np.abs(4 - va) - np.abs(4 - vc)
                    + np.abs(vb - 5) - np.abs(4 - vb) + np.abs(vd - 5) - np.abs(4 - vd))
            hopeful |= gain <= -3
        for i in np.flatnonzero(hopeful).tolist():
            fid = fids[i]
            f = mesh.faces.get(fid)
            if f is None or blocked & set(f):
                continue
            val = [mesh.valence(x) for x in f]
            for k in (0, 1):
                va, vb, vc, vd = (val[(k + m) % 4] for m in range(4))
                delta = (irregular(va + vc - 2) - irregular(va) - irregular(vc)
                         + irregular(vb - 1) - irregular(vb) + irregular(vd - 1) - irregular(vd))
                if delta > -3:
                    continue
                p = pos[self.nodes.rows_of(np.array(f))]
                if np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1).mean() > target:
                    continue
                if self._collapse(fid, k, pos, corners):
                    blocked.update(f)
                    changed = True
                    break
        changed |= self._rotate_edges(pos, target, blocked)
        if self._values["move_dipoles"] and self.planes_on():
            changed |= self._move_dipoles(pos, target, blocked)
        return changed | self._remove_doublets(held)

    def _rotate_edges(self, pos: np.ndarray, target: float, blocked: set[int]) -> bool:
        """Turn edges whose turning leaves fewer nodes without four faces (a node of
        valence five or more next to one of three), if the new edge is not too long."""
        mesh = self.mesh
        changed = False
        # the chains' edges stay
        allowed = self._turn_allowed(set(self._anchor_nodes.tolist()), 1.6 * target, pos)
        # a turn changes the valences in its hexagon only, which is blocked from then on:
        # the edges that could gain are found from the valences read now
        edges = mesh.edges()
        ve = mesh.valences(edges)
        hopeful = (ve.min(axis=1) >= 4) & (ve.sum(axis=1) >= 9)
        for a, b in edges[hopeful].tolist():
            if blocked & {a, b}:
                continue
            h = mesh.hexagon(a, b)
            if h is None or blocked & set(h):
                continue
            best = None
            for turn in (0, 1):
                r = mesh.rotation_gain(a, b, turn)
                if r is None or r[0] > -2 or not allowed(a, b, *r[1]):
                    continue
                rc, re = self.nodes.rows_of(np.array(r[1]))
                length = float(norm(pos[rc] - pos[re]))
                if best is None or (r[0], length) < best[::2]:
                    best = (r[0], turn, length)
            if best is not None and mesh.rotate(a, b, best[1]) is not None:
                blocked.update(h)
                changed = True
        return changed

    def _turn_allowed(self, keep: set[int], longest: float, pos: np.ndarray) -> Any:
        """Which edge turns a-b -> c-e the rules may make: none that removes or makes an
        edge between two chain nodes (in ``keep``), none whose new edge is longer than
        ``longest`` (m)."""
        keys = self.nodes.keys
        # the positions as they are now, per node key (the rules test many turns)
        at = dict(zip(keys.tolist(), pos[self.nodes.rows_of(keys)].tolist(), strict=True))

        def allowed(a: int, b: int, c: int, e: int) -> bool:
            if (a in keep and b in keep) or (c in keep and e in keep):
                return False
            (x0, y0, z0), (x1, y1, z1) = at[c], at[e]
            dx, dy, dz = x0 - x1, y0 - y1, z0 - z1
            return math.sqrt(dx * dx + dy * dy + dz * dz) < longest

        return allowed

    def _move_dipoles(self, pos: np.ndarray, target: float, blocked: set[int]) -> bool:
        """Pairs of edge turns that leave fewer irregular nodes: the first moves a pair of
        valence 3 and 5 nodes without changing their number, the second then cancels it
        against another irregular node. The best pair in the mesh goes first; a new edge
        may be ``dipole_reach`` edge lengths long (across two squares side by side the
        other diagonals are sqrt(5) edges long)."""
        mesh = self.mesh
        allowed = self._turn_allowed(set(self._anchor_nodes.tolist()),
                                     self._values["dipole_reach"] * target, pos)
        search = DipoleSearch(mesh, allowed, blocked)
        changed = False
        for _ in range(8):
            best = search.best()
            if best is None:
                break
            search.make(best)
            changed = True
        return changed

    def _row(self, key: int) -> int:
        """The body-table row of the node with ``key``."""
        return int(self.nodes.rows_of([key])[0])

    def _collapse(self, fid: int, k: int, pos: np.ndarray, corners: set[int]) -> bool:
        """Collapse face ``fid`` along its diagonal from corner ``k`` (``QuadMesh.collapse``),
        the merged node midway; an opening's corner node (``corners``) is the one kept,
        where it is: joined away, the corner went to a node a split had just made,
        which the next join took too, over and over until the edit window closed (a
        window's side then held by no chain)."""
        f = self.mesh.faces[fid]
        if f[(k + 2) % 4] in corners and f[k] not in corners:
            k += 2
        kept = self.mesh.collapse(fid, k)
        if kept is None:
            return False
        self.undone_splits.collapsed(*kept, self.model.time, self._values["split_undo_time"])
        ra, rc = self.nodes.rows_of(np.array(kept))
        if kept[0] not in corners:
            pos[ra] = (pos[ra] + pos[rc]) / 2
        self._drop_node(kept[1])
        return True

    def _drop_node(self, node_id: int) -> None:
        self.undone_splits.forget(node_id)
        self.nodes.remove_rows(self.nodes.indices_of([node_id]))

    def _held_nodes(self) -> set[int]:
        """Keys of the nodes being dragged (held) in the GUI."""
        keys = self.nodes.keys
        flags = self.model.world.bodies.col("flags")[self.nodes.rows_of(keys)]
        return set(keys[(flags & HELD) != 0].tolist())

    def _remove_doublets(self, held: set[int]) -> bool:
        mesh = self.mesh
        changed = False
        again = True
        while again:
            again = False
            for v in mesh.nodes():
                if v not in held and mesh.valence(v) == 2 and \
                        mesh.remove_doublet(v) is not None:
                    self._drop_node(v)
                    changed = again = True
        return changed


def _main_direction(offsets: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The unit direction in the tangent plane (unit ``normal``) along which the
    neighbour ``offsets`` (K, 3) (in that plane) stretch most: the main axis of the sum of
    |u| u u^T, in closed form (0.5 atan2(2 s_xy, s_xx - s_yy) in a tangent basis)."""
    helper = np.array([1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 = np.cross(normal, helper)
    e1 /= norm(e1)
    e2 = np.cross(normal, e1)
    x, y = dot(offsets, e1), dot(offsets, e2)
    w = np.sqrt(x * x + y * y)
    sxx, syy, sxy = float((w * x * x).sum()), float((w * y * y).sum()), float((w * x * y).sum())
    angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    return math.cos(angle) * e1 + math.sin(angle) * e2
