"""Cracks as polylines in 2D: segments, ends (tips or mouths), signed distance, growth.

A crack is the polyline through ``points``. Its left normal n = (−t_y, t_x), with t the unit
tangent of a segment, points to the side Ω⁺ where the Heaviside function is 1. An end that
lies inside the mesh is a tip; an end on or outside the boundary is a mouth (see
:func:`dolfinx_xfem.xfem.cut.snap_tips_to_edges`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["Crack"]


@dataclasses.dataclass(frozen=True)
class Crack:
    """A polyline crack (2D).

    Args:
        points: (n, 2) vertices of the polyline, n >= 2, in order from ``start`` to ``end``.
        name: a label for messages and output.
        tag: the crack's subdomain id in a crack measure (:func:`~dolfinx_xfem.xfem.forms.
            crack_measure`), so that cracks can carry different laws.
    """

    points: np.ndarray
    name: str = "crack"
    tag: int = 1

    def __post_init__(self):
        pts = np.array(self.points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise ValueError(f"crack '{self.name}': points must have shape (n >= 2, 2), got "
                             f"{np.shape(self.points)}")
        if not np.all(np.isfinite(pts)):
            raise ValueError(f"crack '{self.name}': points must be finite")
        lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(lengths <= 1e-14 * max(1.0, float(np.max(np.abs(pts))))):
            raise ValueError(f"crack '{self.name}': segment(s) {np.nonzero(lengths <= 0)[0]} "
                             "have zero length")
        if not isinstance(self.tag, int | np.integer) or isinstance(self.tag, bool):
            raise ValueError(f"crack '{self.name}': tag must be an integer, got {self.tag!r}")
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)

    @property
    def segments(self) -> np.ndarray:
        """(n − 1, 2, 2) segment end points."""
        return np.stack([self.points[:-1], self.points[1:]], axis=1)

    @property
    def length(self) -> float:
        """Total length of the polyline."""
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))

    def grow(self, point, at: str = "end") -> Crack:
        """A new crack with a segment appended from the ``end`` (or ``start``) to ``point``."""
        point = np.asarray(point, dtype=np.float64).reshape(1, 2)
        if at == "end":
            return dataclasses.replace(self, points=np.vstack([self.points, point]))
        if at == "start":
            return dataclasses.replace(self, points=np.vstack([point, self.points]))
        raise ValueError(f"grow: 'at' must be 'start' or 'end', got {at!r}")

    def with_end(self, point, at: str) -> Crack:
        """A new crack whose ``start`` or ``end`` point is moved to ``point``."""
        pts = self.points.copy()
        pts[0 if at == "start" else -1] = point
        return dataclasses.replace(self, points=pts)

    def _nearest(self, x: np.ndarray):
        """(nearest segment k, its parameter s in [0, 1], distance, segment tangents)."""
        a, b = self.points[:-1], self.points[1:]
        t = b - a
        rel = x[:, None, :] - a[None, :, :]
        s = np.clip(np.einsum("msk,sk->ms", rel, t) / np.sum(t * t, axis=1), 0.0, 1.0)
        nearest = a[None] + s[..., None] * t[None]
        dist = np.linalg.norm(x[:, None, :] - nearest, axis=2)
        k = np.argmin(dist, axis=1)
        rows = np.arange(x.shape[0])
        return k, s[rows, k], dist[rows, k], nearest[rows, k], t

    def signed_distance(self, x: np.ndarray) -> np.ndarray:
        """Signed distance of points x (m, 2) to the polyline, positive on the normal's side.

        The sign at a point whose nearest point is a kink uses the mean of the two segment
        normals (pseudo-normal), so it is continuous away from the crack.
        """
        x = np.asarray(x, dtype=np.float64)[:, :2]
        k, sk, dist, nearest, t = self._nearest(x)
        normals = np.stack([-t[:, 1], t[:, 0]], axis=1) / np.linalg.norm(t, axis=1)[:, None]
        n = normals[k].copy()
        at_start = (sk <= 0.0) & (k > 0)
        at_end = (sk >= 1.0) & (k < len(t) - 1)
        n[at_start] += normals[k[at_start] - 1]
        n[at_end] += normals[k[at_end] + 1]
        side = np.einsum("mk,mk->m", x - nearest, n)
        return np.where(side >= 0.0, 1.0, -1.0) * dist

    def arc_length(self, x: np.ndarray) -> np.ndarray:
        """Distance along the polyline from ``points[0]`` to the nearest point of each x (m, 2)."""
        x = np.asarray(x, dtype=np.float64)[:, :2]
        k, sk, _, _, t = self._nearest(x)
        lengths = np.linalg.norm(t, axis=1)
        return np.concatenate([[0.0], np.cumsum(lengths)])[k] + sk * lengths[k]
