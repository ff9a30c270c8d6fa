r"""Crack growth and nucleation by the averaged-stress criterion (paper §4.4, §4.5).

For a UFL tensor σ* (the stress whose normal component a new segment would carry, e.g. σ_e −
(π − π_d) I for the gel) and a cell-wise strength τ_ult, at a point x with averaged stress
σ̄ = ⟨σ*⟩(x) (:class:`~dolfinx_xfem.xfem.averaging.NonlocalAverage`, eq. 13) a plane with
normal n would carry t*(n) = n·σ̄·n. Then:

* **Propagation.** A tip grows when max t*(n) over the admissible planes reaches τ_ult of the
  cell ahead. Admissible are the planes whose crack direction lies within ``kink_limit`` of
  the current one **[choice]** (45°, as MOOSE's rule: before a crack opens the principal
  direction at its tip can be along the crack, and an unlimited rule would turn it sideways).
  The crack grows along the best plane from the tip through the whole cell ahead to its far
  edge (the tip always lies on an element edge); the exit point is kept ``vertex_margin`` × the
  edge's length from its vertices **[choice: 5 %]**, so that no crack runs through a node.
* **Arrest** **[choice]**: a tip stops (an ``arrest`` event, once) when its new segment would
  come within ``arrest_distance`` element sizes of another crack: there the enriched zones would
  overlap, which :class:`~dolfinx_xfem.xfem.enrichment.Enrichment` refuses (cracks must be two
  elements apart; a segment's enriched zone reaches about two elements beside it, hence 3).
* **Barriers** (optional): a tip whose next cell is one of the given barrier cells stops there
  (an ``arrest`` event, once): a material a crack may not enter.
* **Nucleation.** Candidates are given points on the boundary (e.g. the midpoints of bath
  facets) with their cell and outward normal; a candidate nucleates when max t*(n) over the
  planes within ``kink_limit`` of the inward normal reaches its cell's τ_ult and no crack lies
  within ``spacing`` (the Euclidean distance to every segment of every crack polyline, not only
  to its end points). Qualifying candidates are taken by decreasing t*/τ_ult (ties: the
  candidates' order, which is by position), each re-checked against the cracks accepted before
  it. A new crack runs from outside the body through the candidate's cell along the best
  plane; its mouth is open.

Every decision is taken on rank 0 from values reduced over all ranks and broadcast, so the same
cracks grow on any number of ranks.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.averaging import NonlocalAverage
from dolfinx_xfem.xfem.crack import Crack
from dolfinx_xfem.xfem.cut import _INSIDE, _cell_vertices, _continues_inside, _exit, _locate
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.spaces import EnrichedFunctionSpace

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

dolfinx = import_dolfinx()
from mpi4py import MPI  # noqa: E402

__all__ = ["CrackEvent", "CrackGrowth", "GrowthCriterion", "GrowthResult",
           "boundary_candidates", "segment_distance"]

@dataclasses.dataclass(frozen=True)
class GrowthCriterion:
    """Parameters of growth and nucleation (lengths in mesh units)."""

    averaging_length: float
    """l_a of the Gaussian average (eq. 13)."""
    cutoff: float = 3.0
    """Points beyond ``cutoff`` × l_a do not count in the average."""
    kink_limit_degrees: float = 45.0
    """Largest angle between a new segment and the crack's direction (or the inward normal)."""
    vertex_margin: float = 0.05
    """Exit points stay this fraction of the edge's length away from its vertices."""
    arrest_distance: float = 3.0
    """A tip stops when its new segment comes this many element sizes near another crack."""
    spacing: float = math.inf
    """No nucleation within this distance of a crack (mesh units; inf: no nucleation)."""

    def __post_init__(self):
        checks = {
            "averaging_length": (self.averaging_length, 0.0, math.inf),
            "cutoff": (self.cutoff, 0.0, math.inf),
            "kink_limit_degrees": (self.kink_limit_degrees, 0.0, 90.0),
            "vertex_margin": (self.vertex_margin, 0.0, 0.5),
            "arrest_distance": (self.arrest_distance, 0.0, math.inf),
        }
        for name, (value, low, high) in checks.items():
            if not (low < value < high or (name == "kink_limit_degrees" and value == high)):
                raise ValueError(f"GrowthCriterion.{name} must lie in ({low}, {high}), got "
                                 f"{value}")
        if not self.spacing > 0:
            raise ValueError(f"GrowthCriterion.spacing must be positive, got {self.spacing}")


@dataclasses.dataclass(frozen=True)
class CrackEvent:
    """A change of the cracks: ``propagate``, ``nucleate`` or ``arrest``."""

    kind: str
    crack: str
    """The crack's name."""
    position: tuple[float, float]
    """Where the criterion was evaluated: the tip, or the nucleation site."""
    new_tip: tuple[float, float]
    """The tip after the event (= position for an arrest)."""
    traction: float
    """t*, the traction the new segment would carry (its largest admissible value)."""
    strength: float
    """τ_ult of the cell ahead."""


@dataclasses.dataclass(frozen=True)
class GrowthResult:
    """The outcome of one check."""

    cracks: list[Crack]
    events: list[CrackEvent]
    max_ratio: float
    """The largest t*/τ_ult over the tips that may grow and the sites that may nucleate."""

    @property
    def changed(self) -> bool:
        """Did any crack grow or nucleate?"""
        return any(e.kind != "arrest" for e in self.events)


def boundary_candidates(mesh, facets: np.ndarray):
    """Nucleation candidates at the midpoints of boundary facets (local indices, collective).

    Returns:
        ``(points, normals, cells)``: the midpoints (k, 2) and outward unit normals of all
        ranks' facets, sorted by position (the same on every rank), and for each the local cell
        on this rank (−1 where another rank owns it).
    """
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, tdim)
    mesh.topology.create_connectivity(tdim - 1, 0)
    f_to_c = mesh.topology.connectivity(tdim - 1, tdim)
    num_owned_cells = mesh.topology.index_map(tdim).size_local
    x = mesh.geometry.x[:, :2]
    vertices = _cell_vertices(mesh)
    geometry_nodes = dolfinx.mesh.entities_to_geometry(mesh, tdim - 1,
                                                       np.asarray(facets, dtype=np.int32))
    local = []
    for facet, nodes in zip(facets, geometry_nodes, strict=True):
        cell = f_to_c.links(facet)[0]
        if cell >= num_owned_cells:
            continue
        a, b = x[nodes[0]], x[nodes[1]]
        mid = 0.5 * (a + b)
        normal = np.array([b[1] - a[1], a[0] - b[0]]) / np.linalg.norm(b - a)
        if normal @ (vertices[cell].mean(axis=0) - mid) > 0:
            normal = -normal
        local.append((mid, normal, int(cell)))
    rank = mesh.comm.rank
    gathered = mesh.comm.allgather([(m, n, rank, c) for m, n, c in local])
    every = sorted((item for part in gathered for item in part),
                   key=lambda item: (round(item[0][0], 12), round(item[0][1], 12)))
    points = np.array([m for m, *_ in every], dtype=np.float64).reshape(-1, 2)
    normals = np.array([n for _, n, *_ in every], dtype=np.float64).reshape(-1, 2)
    cells = np.array([c if r == rank else -1 for *_, r, c in every], dtype=np.int32)
    return points, normals, cells


def segment_distance(p, q, points: np.ndarray) -> float:
    """Euclidean distance between the segment p–q and a polyline (0 if they cross)."""
    p, q = np.asarray(p, dtype=np.float64), np.asarray(q, dtype=np.float64)
    a, b = points[:-1], points[1:]

    def to_segments(x, a, b):
        t = b - a
        s = np.clip(np.einsum("sk,sk->s", x - a, t) / np.einsum("sk,sk->s", t, t), 0.0, 1.0)
        return np.linalg.norm(x - (a + s[:, None] * t), axis=1)

    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    d = np.minimum(to_segments(p, a, b), to_segments(q, a, b))
    if np.linalg.norm(q - p) > 0:
        pq = np.broadcast_to(p, a.shape), np.broadcast_to(q, a.shape)
        d = np.minimum(d, np.minimum(to_segments(a, *pq), to_segments(b, *pq)))
        crossing = ((cross(q - p, a - p) * cross(q - p, b - p) < 0)
                    & (cross(b - a, p - a) * cross(b - a, q - a) < 0))
        d[crossing] = 0.0
    return float(d.min())


def _pair(x) -> tuple[float, float]:
    return float(x[0]), float(x[1])


def _best_plane(stress: np.ndarray, reference: np.ndarray, kink_limit: float):
    """The crack direction within ``kink_limit`` of ``reference`` whose plane carries most.

    t*(n) = n·σ·n with n the left normal of the direction; the maximum over the admissible
    range is at the principal direction or at a limit of the range (t* is a sinusoid of twice
    the angle), so those candidates are compared.

    Returns:
        ``(direction, traction)``.
    """
    s = stress[:2, :2]
    base = math.atan2(reference[1], reference[0])
    # n = (−sin θ, cos θ): t(θ) = m + r cos(2θ − 2θ₁) with the direction θ₁ of largest t
    m = 0.5 * (s[0, 0] + s[1, 1])
    a, b = 0.5 * (s[1, 1] - s[0, 0]), -0.5 * (s[0, 1] + s[1, 0])
    principal = 0.5 * math.atan2(b, a)  # cos(2θ − 2θ₁) = 1
    offset = (principal - base + 0.5 * math.pi) % math.pi - 0.5 * math.pi  # in [−90°, 90°)
    options = [max(-kink_limit, min(kink_limit, offset))]
    best_theta, best = 0.0, -math.inf
    for delta in options + [-kink_limit, kink_limit]:
        theta = base + delta
        traction = m + a * math.cos(2 * theta) + b * math.sin(2 * theta)
        if traction > best:
            best_theta, best = theta, traction
    return np.array([math.cos(best_theta), math.sin(best_theta)]), best


def _exit_point(tri: np.ndarray, p: np.ndarray, d: np.ndarray, margin: float):
    """Where the ray p + s d leaves the triangle, moved ``margin`` × edge length off vertices."""
    s, i = _exit(tri, p, d)
    a, b = tri[i], tri[(i + 1) % 3]
    q = p + s * d
    e = b - a
    lam = min(max((q - a) @ e / (e @ e), margin), 1.0 - margin)
    return a + lam * e


class CrackGrowth:
    """Checks the cracks' tips and the nucleation candidates against the strength (collective).

    Args:
        space: the enriched space.
        stress: the UFL tensor σ* (2×2 or 3×3) whose normal component a new segment carries.
        strength: τ_ult, a cell-wise (DG0) Function.
        criterion: the parameters.
        candidates: nucleation sites ``(points, normals, cells)`` as from
            :func:`boundary_candidates`, or None for no nucleation.
        quadrature_degree: the points the stress is averaged over.
        name: names of nucleated cracks are ``f"{name} {k}"``, k counting all cracks.
        barrier_cells: local cells (owned or ghost) no crack may enter: a tip whose next cell
            is one of them stops. None: none.
    """

    def __init__(self, space: EnrichedFunctionSpace, stress, strength, criterion:
                 GrowthCriterion, *, candidates=None, quadrature_degree: int = 4,
                 name: str = "crack", barrier_cells=None):
        mesh = space.function_space.mesh
        self.mesh, self.criterion, self.strength, self.name = mesh, criterion, strength, name
        self.average = NonlocalAverage(stress, space, length=criterion.averaging_length,
                                       cutoff=criterion.cutoff,
                                       quadrature_degree=quadrature_degree)
        self._vertices = _cell_vertices(mesh)
        self._cell_size = np.max(np.linalg.norm(
            self._vertices - np.roll(self._vertices, 1, axis=1), axis=2), axis=1)
        self._h = mesh.comm.allreduce(float(self._cell_size.max(initial=0.0)), op=MPI.MAX)
        self._barrier = np.zeros(len(self._vertices), dtype=bool)
        if barrier_cells is not None:
            self._barrier[np.asarray(barrier_cells, dtype=np.int64)] = True
        self._arrested: set[tuple[str, str]] = set()
        if candidates is None:
            candidates = (np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=np.int32))
        self.candidates = candidates
        points, _, cells = candidates
        if len(points) and not math.isfinite(criterion.spacing):
            raise ValueError("nucleation candidates need a finite GrowthCriterion.spacing")
        owned = cells >= 0
        local = np.zeros((len(points), 2))
        local[owned, 0] = self._cell_values(strength, cells[owned])
        local[owned, 1] = self._cell_size[cells[owned]]
        reduced = np.empty_like(local)
        mesh.comm.Allreduce(local, reduced, op=MPI.SUM)
        self._candidate_strength, candidate_size = reduced[:, 0], reduced[:, 1]
        if len(points) and criterion.spacing < candidate_size.max():
            raise ValueError(f"GrowthCriterion.spacing = {criterion.spacing:g} is smaller than "
                             f"an element at the nucleation sites ({candidate_size.max():g})")
        if np.any(self._candidate_strength <= 0):
            raise ValueError("the strength must be positive at every nucleation site")

    @property
    def arrested(self) -> list[tuple[str, str]]:
        """The tips that stopped for good: (crack name, "start" or "end"), sorted."""
        return sorted(self._arrested)

    @arrested.setter
    def arrested(self, tips) -> None:
        self._arrested = {(str(name), str(at)) for name, at in tips}

    @staticmethod
    def _cell_values(function, cells: np.ndarray) -> np.ndarray:
        return function.x.array[function.function_space.dofmap.list[cells, 0]]

    def tips(self, cracks: Sequence[Crack]):
        """The ends of the cracks that lie inside the mesh (collective).

        Returns:
            A list of (crack index, "start" or "end", tip position, unit direction).
        """
        found = []
        for k, crack in enumerate(cracks):
            for at in ("start", "end"):
                pts = crack.points if at == "end" else crack.points[::-1]
                tip, before = pts[-1], pts[-2]
                t = (tip - before) / np.linalg.norm(tip - before)
                if _continues_inside(self.mesh, self._vertices, tip, t, self._h):
                    found.append((k, at, tip, t))
        return found

    def check(self, cracks: Sequence[Crack], enrichment: Enrichment) -> GrowthResult:
        """Grow every tip that reaches the strength by one element, nucleate where it is due.

        Args:
            cracks: the cracks as analysed (``enrichment.cut.cracks``: tips on edges).
            enrichment: the current crack state (the stress is that of the current fields).

        Returns:
            The new cracks (the same objects where nothing changed), the events, the ratio.
        """
        comm = self.mesh.comm
        cracks = list(cracks)
        tips = [t for t in self.tips(cracks) if (cracks[t[0]].name, t[1]) not in self._arrested]
        sites, normals, _ = self.candidates
        points = np.concatenate([np.array([t[2] for t in tips]).reshape(-1, 2), sites])
        stress = self.average.evaluate(points, enrichment)
        kink = math.radians(self.criterion.kink_limit_degrees)
        # Rank 0 chooses the planes, so that every rank continues with the same directions.
        plan = None
        if comm.rank == 0:
            plan = [_best_plane(stress[j], tips[j][3], kink) for j in range(len(tips))]
            plan += [_best_plane(stress[len(tips) + j], -normals[j], kink)
                     for j in range(len(sites))]
        plan = comm.bcast(plan, root=0)
        ahead = [self._advance(tip, direction) for (_, _, tip, _), (direction, _) in
                 zip(tips, plan[: len(tips)], strict=True)]
        decision = None
        if comm.rank == 0:
            decision = self._decide(cracks, tips, plan, ahead)
        need = comm.bcast(decision[1] if comm.rank == 0 else None, root=0)
        # The cells of the qualifying sites say where the new cracks end.
        exits = self._nucleation_exits(need, plan[len(tips):])
        if comm.rank == 0:
            decision = self._nucleate(decision[0], need, plan[len(tips):], exits)
        result, arrested = comm.bcast(decision if comm.rank == 0 else None, root=0)
        self._arrested.update(arrested)
        return result

    def _advance(self, tip: np.ndarray, direction: np.ndarray):
        """The cell ahead: (strength, exit point, size, barrier?), or None outside (collective)."""
        cell, margin = _locate(self.mesh, self._vertices, tip + 1e-7 * self._h * direction)
        data = np.zeros(5)
        if cell >= 0:
            q = _exit_point(self._vertices[cell], tip, direction, self.criterion.vertex_margin)
            data[:] = self._cell_values(self.strength, np.array([cell]))[0], *q, \
                self._cell_size[cell], float(self._barrier[cell])
        data = self.mesh.comm.allreduce(data, op=MPI.SUM)
        return None if margin < -_INSIDE else (data[0], data[1:3], data[3], data[4] > 0)

    def _decide(self, cracks, tips, plan, ahead):
        """Rank 0: the tips that grow or stop; the sites that may nucleate, best first."""
        events, new, arrested = [], list(cracks), []
        max_ratio = -math.inf
        for (k, at, tip, _), (_, traction), cell in zip(tips, plan, ahead, strict=False):
            if cell is None:
                continue
            strength, q, size, barrier = cell
            name = cracks[k].name
            others = [c for i, c in enumerate(new) if i != k]
            if barrier or any(segment_distance(tip, q, c.points)
                              < self.criterion.arrest_distance * size for c in others):
                events.append(CrackEvent("arrest", name, _pair(tip), _pair(tip),
                                         float(traction), float(strength)))
                arrested.append((name, at))
                continue
            max_ratio = max(max_ratio, traction / strength)
            if traction >= strength:
                new[k] = new[k].grow(q, at=at)
                events.append(CrackEvent("propagate", name, _pair(tip), _pair(q),
                                         float(traction), float(strength)))
        sites = self.candidates[0]
        ratios = np.array([plan[len(tips) + j][1] for j in range(len(sites))]
                          ) / self._candidate_strength
        free = self._far_from(new, sites)
        if free.any():
            max_ratio = max(max_ratio, float(ratios[free].max()))
        # ratios equal to 10 digits are ties, taken in the candidates' order (by position), so
        # that round-off (e.g. another number of ranks) cannot reorder them
        order = [j for j in np.argsort(-np.round(ratios, 10), kind="stable")
                 if free[j] and ratios[j] >= 1.0]
        return (new, events, max_ratio, arrested), order

    def _far_from(self, cracks, points: np.ndarray) -> np.ndarray:
        """Which points lie at least the spacing away from every crack polyline."""
        free = np.ones(len(points), dtype=bool)
        for crack in cracks:
            free &= np.abs(crack.signed_distance(points)) >= self.criterion.spacing
        return free

    def _nucleation_exits(self, sites: list[int], plan) -> np.ndarray:
        """Exit points of the new cracks through the candidates' cells (collective)."""
        _, _, cells = self.candidates
        local = np.zeros((len(sites), 2))
        for i, j in enumerate(sites):
            if cells[j] >= 0:
                local[i] = _exit_point(self._vertices[cells[j]], self.candidates[0][j],
                                       plan[j][0], self.criterion.vertex_margin)
        total = np.empty_like(local)
        self.mesh.comm.Allreduce(local, total, op=MPI.SUM)
        return total

    def _nucleate(self, decided, sites, plan, exits):
        """Rank 0: accept the sites in order while they keep the spacing to every crack.

        Returns:
            ``(result, arrested)``: the check's result and the tips that stopped now.
        """
        new, events, max_ratio, arrested = decided
        points, _, _ = self.candidates
        for j, q in zip(sites, exits, strict=True):
            site = points[j]
            if not self._far_from(new, site[None])[0]:
                continue
            direction, traction = plan[j]
            outside = site - 2.0 * np.linalg.norm(q - site) * direction
            crack = Crack([outside, q], name=f"{self.name} {len(new)}",
                          tag=new[0].tag if new else 1)
            new.append(crack)
            events.append(CrackEvent("nucleate", crack.name, _pair(site), _pair(q),
                                     float(traction), float(self._candidate_strength[j])))
        return GrowthResult(new, events, max_ratio), arrested
