"""The dynamic window controller's view of the obstacles around the robot: a rolling window of the map's
occupied cells and the latest scan's points (:class:`LocalField`), the body rectangle's clearance on it
(:func:`footprint_clearance`), and the obstacle-aware distance to the local goal (:class:`GoalField`, the
wavefront distance move_base scores its goal distance by).

Frames: ``map`` (m). All functions take arrays of any shape and work on them at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

from ..grid import OccupancyGrid
from ..planning.fields import grid_graph

#: the 16 moves (drow, dcol) of the goal field's Dijkstra (within 3 % of the Euclidean length)
MOVES16 = np.array(
    [(dr, dc) for dr in range(-2, 3) for dc in range(-2, 3) if (dr, dc) != (0, 0) and math.gcd(dr, dc) == 1]
)


class LocalField:
    """The obstacles within a square window around ``centre`` (half side ``half``, m, cells of
    ``resolution`` m): the map's occupied cells (at their centres), the cells beyond the map's border, and
    the points (K, 2) of the latest scan (where they are), as move_base's rolling local costmap holds them.

    For every cell the field keeps the obstacle point nearest to its centre (a Euclidean distance transform
    over the cells): :meth:`at` is the distance from a query point to that obstacle point (an upper bound
    of the true clearance, exact to about a cell, exact at contact), :meth:`bound` the cell-centre distance
    minus a cell diagonal (a lower bound). Obstacles beyond the window are not seen."""

    def __init__(
        self,
        grid: OccupancyGrid,
        points: np.ndarray,
        centre: tuple[float, float],
        half: float,
        resolution: float,
    ) -> None:
        self.resolution = res = resolution
        self.centre = centre
        self.half = half
        self.n = n = int(math.ceil(2.0 * half / res))
        gx, gy = grid.origin
        # on the map's lattice when the resolutions agree (the map's cells are then the field's)
        x0 = gx + math.floor((centre[0] - half - gx) / res) * res
        y0 = gy + math.floor((centre[1] - half - gy) / res) * res
        self.origin = (x0, y0)
        cx = x0 + (np.arange(n) + 0.5) * res
        cy = y0 + (np.arange(n) + 0.5) * res
        gxmax, gymax = gx + grid.width * grid.resolution, gy + grid.height * grid.resolution
        occ = ~(((cy >= gy) & (cy < gymax))[:, None] & ((cx >= gx) & (cx < gxmax))[None, :])
        px = np.broadcast_to(cx[None, :], (n, n)).copy()  # each occupied cell's obstacle point
        py = np.broadcast_to(cy[:, None], (n, n)).copy()
        for xy in (
            self._map_obstacles(grid, x0, y0, n * res),
            np.asarray(points, dtype=float).reshape(-1, 2),
        ):
            r, c = self._cell(xy[:, 0], xy[:, 1])
            inside = (r >= 0) & (r < n) & (c >= 0) & (c < n)
            r, c = r[inside], c[inside]
            occ[r, c] = True
            px[r, c], py[r, c] = xy[inside, 0], xy[inside, 1]
        if occ.any():
            dist, (ri, ci) = ndimage.distance_transform_edt(~occ, return_indices=True)
            self._dist = (dist * res).ravel()
            self._nx, self._ny = px[ri, ci].ravel(), py[ri, ci].ravel()
        else:
            self._dist = np.full(n * n, np.inf)
            self._nx = self._ny = np.full(n * n, np.inf)

    @staticmethod
    def _map_obstacles(grid: OccupancyGrid, x0: float, y0: float, size: float) -> np.ndarray:
        """(K, 2) centres of the map's occupied cells inside the window [x0, x0 + size] x [y0, y0 + size]."""
        gres, (gx, gy) = grid.resolution, grid.origin
        c0 = max(0, int(math.floor((x0 - gx) / gres)))
        r0 = max(0, int(math.floor((y0 - gy) / gres)))
        c1 = min(grid.width, int(math.ceil((x0 + size - gx) / gres)) + 1)
        r1 = min(grid.height, int(math.ceil((y0 + size - gy) / gres)) + 1)
        if c1 <= c0 or r1 <= r0:
            return np.zeros((0, 2))
        rows, cols = np.nonzero(grid.occupied()[r0:r1, c0:c1])
        return np.stack([gx + (cols + c0 + 0.5) * gres, gy + (rows + r0 + 0.5) * gres], axis=-1)

    def _cell(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        inv = 1.0 / self.resolution
        return (
            np.floor((y - self.origin[1]) * inv).astype(np.intp),
            np.floor((x - self.origin[0]) * inv).astype(np.intp),
        )

    def _index(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Flat cell indices of world points (x, y), clipped into the window (a point beyond it takes the
        edge's cell)."""
        inv, top = 1.0 / self.resolution, self.n - 1.0
        u = (x - self.origin[0]) * inv
        v = (y - self.origin[1]) * inv
        np.clip(u, 0.0, top, out=u)
        np.clip(v, 0.0, top, out=v)
        k = v.astype(np.intp)
        k *= self.n
        k += u.astype(np.intp)
        return k

    def covers(self, x: float, y: float, reach: float) -> bool:
        """Whether the window holds every point within ``reach`` (m) of (x, y), so that lookups there see
        every obstacle up to ``reach`` minus their distance from (x, y)."""
        return max(abs(x - self.centre[0]), abs(y - self.centre[1])) + reach <= self.half

    def nearest(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(...,) x and y (m) of the obstacle point nearest to the centre of each world point's cell."""
        k = self._index(x, y)
        return self._nx[k], self._ny[k]

    def at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(...,) the distance (m) from world points to the obstacle point nearest their cell's centre."""
        nx, ny = self.nearest(x, y)
        return np.hypot(x - nx, y - ny)

    def bound(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(...,) a lower bound (m) of the distance from world points to the nearest obstacle."""
        return self._dist[self._index(x, y)] - math.sqrt(2.0) * self.resolution


@dataclass(frozen=True, eq=False)
class Poses:
    """Body poses, all arrays of one shape: positions x, y (m) and heading cosines and sines."""

    x: np.ndarray
    y: np.ndarray
    cos: np.ndarray
    sin: np.ndarray

    @staticmethod
    def of(poses: np.ndarray) -> Poses:
        """From an (..., 3) array of [x, y, theta]."""
        return Poses(poses[..., 0], poses[..., 1], np.cos(poses[..., 2]), np.sin(poses[..., 2]))

    def take(self, index: np.ndarray) -> Poses:
        """The poses at flat ``index`` (1-D)."""
        return Poses(*(np.ravel(a)[index] for a in (self.x, self.y, self.cos, self.sin)))

    def place(self, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World x, y (B, ...) of base_link points ``local`` (B, 2) at each pose (...): the points lead, so
        numpy's inner loops run along the poses."""
        extra = (slice(None),) + (None,) * np.ndim(self.x)
        lx, ly = local[:, 0][extra], local[:, 1][extra]
        return self.x + lx * self.cos - ly * self.sin, self.y + lx * self.sin + ly * self.cos


def outline(half_extent: tuple[float, float], spacing: float) -> np.ndarray:
    """(B, 2) points on the boundary of the body rectangle (base_link, m), corners included, no two
    neighbours farther apart than ``spacing`` (m)."""
    hl, hw = half_extent
    xs = np.linspace(-hl, hl, max(1, math.ceil(2.0 * hl / spacing - 1e-9)) + 1)
    ys = np.linspace(-hw, hw, max(1, math.ceil(2.0 * hw / spacing - 1e-9)) + 1)[1:-1]
    return np.concatenate(
        [
            np.stack([xs, np.full_like(xs, -hw)], -1),
            np.stack([xs, np.full_like(xs, hw)], -1),
            np.stack([np.full_like(ys, -hl), ys], -1),
            np.stack([np.full_like(ys, hl), ys], -1),
        ]
    )


def spine(half_extent: tuple[float, float], spacing: float) -> tuple[np.ndarray, float]:
    """(P, 2) centres (base_link, m) of discs of radius min(half_extent) along the body's long axis, no two
    farther apart than ``spacing`` (m), and that radius: an obstacle inside one of them is inside the body."""
    hl, hw = half_extent
    reach = abs(hl - hw)
    along = np.linspace(-reach, reach, max(1, math.ceil(2.0 * reach / spacing - 1e-9) + 1))
    zeros = np.zeros_like(along)
    return (np.stack([along, zeros], -1) if hl >= hw else np.stack([zeros, along], -1)), min(hl, hw)


def _edge_clearance(field: LocalField, poses: Poses, half_extent: tuple[float, float]) -> np.ndarray:
    """(M,) the exact distance (m) from the body rectangle at M poses (1-D) to the obstacle points the field
    finds nearest to its outline (two cells apart); 0 for one on or in it."""
    hl, hw = half_extent
    nx, ny = field.nearest(*poses.place(outline(half_extent, 2.0 * field.resolution)))  # (B, M)
    nx -= poses.x
    ny -= poses.y
    u = np.abs(nx * poses.cos + ny * poses.sin) - hl  # the points in base_link, beyond the body's sides
    w = np.abs(ny * poses.cos - nx * poses.sin) - hw
    np.maximum(u, 0.0, out=u)
    np.maximum(w, 0.0, out=w)
    u *= u
    w *= w
    u += w
    return np.sqrt(np.min(u, axis=0))


def _inner_clearance(field: LocalField, poses: Poses, half_extent: tuple[float, float]) -> np.ndarray:
    """(...,) the least distance (m) from the spine discs (inside the body) to the obstacle points the field
    finds nearest to their centres: an upper bound of the body's clearance, negative when an obstacle lies
    in a disc."""
    discs, radius = spine(half_extent, field.resolution)
    return np.min(field.at(*poses.place(discs)), axis=0) - radius


def footprint_clearance(
    field: LocalField, poses: Poses, half_extent: tuple[float, float], cap: float
) -> np.ndarray:
    """(...,) the distance (m) from the body rectangle at ``poses`` to the nearest obstacle of ``field``; 0
    when one lies on or in the body, negative when one lies inside its middle (in a spine disc). Values at
    or above ``cap`` (m) are lower bounds only: a pose whose centre is surely more than circumradius + cap
    from every obstacle is not looked at further. Otherwise the value is the exact distance to a real
    obstacle point, so never below the truth, and exact when the nearest obstacle is one a boundary point
    finds.

    The nearest obstacle of a rectangle is the nearest obstacle of some point of its boundary, so the
    field gives the obstacle points nearest to the outline (two cells apart) of the poses that may be
    near, and the rectangle's exact distance to those is taken."""
    shape = np.shape(poses.x)
    out = np.ravel(field.bound(poses.x, poses.y) - math.hypot(*half_extent))  # the circumscribed disc
    near = np.flatnonzero(out < cap)
    if near.size:
        some = poses.take(near)
        out[near] = np.minimum(
            _edge_clearance(field, some, half_extent), _inner_clearance(field, some, half_extent)
        )
    return out.reshape(shape)


def least_clearance(
    field: LocalField, poses: Poses, half_extent: tuple[float, float], cap: float
) -> np.ndarray:
    """(S,) the least :func:`footprint_clearance` (m) along each of S trajectories of N poses ((S, N)
    arrays), the same values, found looking at the outline only of the poses that may hold a
    trajectory's least: those whose lower bound (the circumscribed disc) is below both ``cap`` and the
    trajectory's least upper bound (the spine discs, inside the body)."""
    lower = field.bound(poses.x, poses.y) - math.hypot(*half_extent)
    inner = _inner_clearance(field, poses, half_extent)
    upper = np.minimum(np.min(inner, axis=1), cap)
    near = np.flatnonzero(lower <= upper[:, None])
    least = np.minimum(np.min(inner, axis=1), np.maximum(np.min(lower, axis=1), cap))
    if near.size:
        edge = np.full(np.shape(poses.x), np.inf)
        edge.flat[near] = _edge_clearance(field, poses.take(near), half_extent)
        least = np.minimum(least, np.min(edge, axis=1))
    return least


class GoalField:
    """The obstacle-aware distance (m) to a target point over the field's window: a 16-connected Dijkstra
    on cells of ``cell`` m whose centres have at least ``clearance`` (m) to every obstacle (where the
    body's centre may be; move_base's goal distance wavefront, which keeps out of cells closer than the
    inscribed radius), from the free cell nearest the target. :meth:`distance` interpolates it between the
    free cells' centres; a point with no reachable free cell around it gets the straight-line distance
    plus the window's side."""

    def __init__(self, field: LocalField, target: tuple[float, float], clearance: float, cell: float) -> None:
        self.cell = cell
        self.target = target
        self.origin = field.origin
        self.penalty = field.n * field.resolution
        n = max(1, int(math.floor(field.n * field.resolution / cell)))
        centres = self.origin[0] + (np.arange(n) + 0.5) * cell, self.origin[1] + (np.arange(n) + 0.5) * cell
        gx, gy = np.meshgrid(*centres)
        free = field.at(gx, gy) >= clearance
        self.shape = (n, n)
        self.key = self._cell_of(target)
        dist = np.full(n * n, np.inf)
        if free.any():
            r, c = self.key
            if not free[r, c]:  # the nearest free cell stands for a target inside an obstacle's margin
                _, (ri, ci) = ndimage.distance_transform_edt(~free, return_indices=True)
                r, c = int(ri[r, c]), int(ci[r, c])
            dist = dijkstra(grid_graph(free, MOVES16, cell), indices=r * n + c)
        self.dist = dist.reshape(n, n)

    def _cell_of(self, xy: tuple[float, float]) -> tuple[int, int]:
        n = self.shape[0]
        r = int(math.floor((xy[1] - self.origin[1]) / self.cell))
        c = int(math.floor((xy[0] - self.origin[0]) / self.cell))
        return min(max(r, 0), n - 1), min(max(c, 0), n - 1)

    def same_cell(self, xy: tuple[float, float]) -> bool:
        """Whether ``xy`` lies in the target's cell (the field then needs no rebuilding for it)."""
        return self._cell_of(xy) == self.key

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(...,) the distance (m) from world points to the target around the obstacles."""
        n = self.shape[0]
        u = np.clip((x - self.origin[0]) / self.cell - 0.5, 0.0, n - 1.0)
        v = np.clip((y - self.origin[1]) / self.cell - 0.5, 0.0, n - 1.0)
        c0 = np.minimum(u.astype(np.intp), n - 2) if n > 1 else np.zeros_like(u, dtype=np.intp)
        r0 = np.minimum(v.astype(np.intp), n - 2) if n > 1 else np.zeros_like(v, dtype=np.intp)
        fu, fv = u - c0, v - r0
        c1, r1 = np.minimum(c0 + 1, n - 1), np.minimum(r0 + 1, n - 1)
        corners = (
            (r0, c0, (1.0 - fu) * (1.0 - fv)),
            (r0, c1, fu * (1.0 - fv)),
            (r1, c0, (1.0 - fu) * fv),
            (r1, c1, fu * fv),
        )
        total = np.zeros(np.shape(x))
        weight = np.zeros(np.shape(x))
        for rr, cc, w in corners:  # the four corners of the interpolation, each over all points at once
            d = self.dist[rr, cc]
            ok = np.isfinite(d)
            total += np.where(ok, w * np.where(ok, d, 0.0), 0.0)
            weight += np.where(ok, w, 0.0)
        straight = np.hypot(x - self.target[0], y - self.target[1])
        return np.where(weight > 1e-9, total / np.maximum(weight, 1e-9), straight + self.penalty)
