"""The paper's Hopfield map refinement (section 2), made safe by construction.

Method (DESIGN.md 1.1, docs/refinement.md):

1. Threshold: a cell is occupied (+1) when p >= 0.1, free (-1) otherwise.
2. Cut the map into b x b blocks (the map is padded at its top and right by repeating the last row and
   column, so a border block sees its own content continued rather than invented free space).
3. Each block is a Hopfield network of N = b*b neurons storing six patterns -- full, empty, top, bottom,
   left and right half filled -- with Hebbian weights W = sum_mu xi_mu xi_mu^T and a zero diagonal.
   Neurons are updated asynchronously in raster order (row 0 = the bottom row of the block, then left to
   right), x_k <- sign(sum_j W_kj x_j), keeping x_k when the field is exactly 0, until a whole sweep
   changes nothing. Asynchronous updates never raise the energy E = -1/2 x^T W x, so this terminates.
4. Mixture rule: the fixed point is mapped to the stored pattern with the largest overlap (the nearest in
   Hamming distance); ties go to the uniform patterns (full, empty) first, then to the pattern that
   overlaps the block's thresholded input most, then to the order full, empty, top, bottom, left, right.
   For even b the fixed points are the 14 quadrant-uniform, non-checkerboard states, so the rule reads:
   three or four occupied quadrants -> full, zero or one -> empty, two adjacent -> that half.
5. Safety rule (mode "safe", the default): the literal result erases walls 1-3 cells thick, so the
   refined map keeps every thresholded obstacle except isolated single-cell speckles (an occupied cell
   with no other occupied cell within the robot's size, where the Hopfield map is free): obstacles of two
   cells or more are never removed. It adds cells only where the clearance of the thresholded map is
   one cell: the Hopfield blocks' cells with obstacles on ``block_sides`` (default 2: notches and inner
   corners) of their four edges, and the free gaps at most ``gap_width`` wide (holes in thin walls) next
   to an obstacle, so no distance to the nearest obstacle shrinks by more than one cell and a passage
   narrows by at most one cell on each side, wherever the block grid falls.
   Last, free 4-connected components smaller than the robot's footprint are filled (the robot cannot
   stand in them).

Speed: the weights have rank <= 6 (rank 3 for even b: the six patterns are three +/- pairs), so a neuron's
field is sum_mu xi_mu[k] m_mu - P x_k with the overlaps m = xi x. Neurons with the same pattern values
(a "class": a quadrant for even b) see the same field, and a run of consecutive same-class neurons in the
update order settles in closed form (see :func:`settle`): one sweep is 2b (3b for odd b) vector steps over
all blocks at once instead of b*b neuron updates.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from scipy import ndimage

from ..errors import BadInput
from ..grid import PAPER_THRESHOLD, OccupancyGrid
from ..interfaces import ComponentContext, RobotGeometry
from ..params import parse_params, require
from .threshold import as_binary_grid, threshold_cells

PATTERN_NAMES = ("full", "empty", "top", "bottom", "left", "right")
FULL, EMPTY, TOP, BOTTOM, LEFT, RIGHT = range(6)
_UNIFORM = np.array([True, True, False, False, False, False])
_FOUR = ndimage.generate_binary_structure(2, 1)  # 4-connectivity for free components


# ----------------------------------------------------------------------------------------------------------
# The network: patterns, weights, energy, the literal update (the oracle) and the closed-form update
# ----------------------------------------------------------------------------------------------------------


def stored_patterns(b: int) -> np.ndarray:
    """(6, b, b) int8 patterns with values -1 (free) / +1 (occupied), in PATTERN_NAMES order.

    Axis 1 is the block's row = y (row 0 at the bottom, as in OccupancyGrid), axis 2 its column = x.
    A half is floor(b/2) rows or columns: for odd b the middle row (column) is free in the top and bottom
    (left and right) patterns, so a "half filled" pattern never fills more than half of the block.
    """
    half = b // 2
    rows = np.broadcast_to(np.arange(b)[:, None], (b, b))
    cols = rows.T
    filled = [
        np.ones((b, b), dtype=bool),
        np.zeros((b, b), dtype=bool),
        rows >= b - half,
        rows < half,
        cols < half,
        cols >= b - half,
    ]
    return np.where(np.stack(filled), 1, -1).astype(np.int8)


def hebbian_weights(patterns: np.ndarray) -> np.ndarray:
    """(N, N) float64 Hebbian weights W = sum_mu xi_mu xi_mu^T with a zero diagonal, N = b*b."""
    xi = patterns.reshape(len(patterns), -1).astype(np.float64)
    w = xi.T @ xi
    np.fill_diagonal(w, 0.0)
    return w


def energy(states: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(K,) Hopfield energies E = -1/2 x^T W x of K states (K, N)."""
    x = states.astype(np.float64)
    return -0.5 * np.einsum("kn,kn->k", x @ weights, x)


def settle_literal(
    states: np.ndarray,
    weights: np.ndarray,
    on_step: Callable[[np.ndarray], None] | None = None,
) -> tuple[np.ndarray, int]:
    """The literal asynchronous update, one neuron at a time in raster order, for K blocks at once.

    states: (K, N) int8 in {-1, +1}. Each step sets x_k = sign(sum_j W_kj x_j) in every block (x_k kept
    when the field is 0) and calls ``on_step(states)``. Sweeps repeat until one changes nothing.
    Returns the fixed points (K, N) and the number of sweeps that changed something. O(N^2) per sweep: the reference that
    :func:`settle` is tested against.
    """
    x = np.array(states, dtype=np.int8)
    sweeps = 0
    while True:
        sweeps += 1
        changed = False
        for k in range(x.shape[1]):
            h = x @ weights[:, k]
            new = np.where(h > 0, 1, np.where(h < 0, -1, x[:, k])).astype(np.int8)
            changed |= bool(np.any(new != x[:, k]))
            x[:, k] = new
            if on_step is not None:
                on_step(x)
        if not changed:
            return x, sweeps - 1


@dataclass(frozen=True, eq=False)
class RunTable:
    """The raster update order of a b x b block cut into runs: the stretches of a row whose neurons have
    equal pattern values (for even b a row's left and right half; for odd b also its middle cell).

    xi: (N, P) int8 pattern values per neuron. starts, lengths: (R,) int64 run start (flat index in the
    block) and length. signatures: (R, P) int8 the pattern values of each run. classes: (R,) int64 the
    run's class (its distinct signature; C classes). class_signatures: (C, P) int8 the pattern values of
    each class. gram: (C, C) int32 class signature dot products, so the field shared by a class-c neuron
    is G_c = sum_c' gram[c, c'] * (sum of x over class c')."""

    xi: np.ndarray
    starts: np.ndarray
    lengths: np.ndarray
    signatures: np.ndarray
    classes: np.ndarray
    class_signatures: np.ndarray
    gram: np.ndarray

    @staticmethod
    def of(patterns: np.ndarray) -> RunTable:
        b = patterns.shape[-1]
        xi = patterns.reshape(len(patterns), -1).T.copy()
        row_start = np.arange(len(xi)) % b == 0
        new_run = row_start | np.r_[True, np.any(xi[1:] != xi[:-1], axis=1)]
        starts = np.flatnonzero(new_run)
        lengths = np.diff(np.r_[starts, len(xi)])
        signatures = xi[starts]
        distinct, classes = np.unique(signatures, axis=0, return_inverse=True)
        gram = distinct.astype(np.int32) @ distinct.T.astype(np.int32)
        return RunTable(xi, starts, lengths, signatures, classes.ravel(), distinct, gram)

    @property
    def segments(self) -> tuple[np.ndarray, np.ndarray]:
        """Column offsets (S,) and lengths (S,) of the runs of one block row (the same in every row)."""
        first_row = self.starts < self.block_size
        return self.starts[first_row], self.lengths[first_row]

    @property
    def block_size(self) -> int:
        return int(round(np.sqrt(len(self.xi))))


def run_dtype(b: int) -> type[np.signedinteger]:
    """The smallest integer type that holds the fields of a b x b block: |2G| <= 12 b^2 + 11."""
    return np.int16 if 12 * b * b + 11 <= np.iinfo(np.int16).max else np.int32


def _sweep(g: np.ndarray, sums: np.ndarray, first: np.ndarray, table: RunTable) -> None:
    """One asynchronous raster sweep over K blocks, a run at a time (modifies the arrays in place).

    g: (C, K) the field G_c of each class (sum_mu xi_mu[c] m_mu with m the overlaps). sums, first:
    (R, K) the sum and the first value of each run. Closed form of a run: its neurons share G and the
    field of neuron k is h = G - P x_k. The first neuron becomes sign(h), keeping its value when h = 0,
    i.e. sign(2G - (2P - 1) x_first) (h is an integer). If it flips, G moves by 2P in its new direction,
    so |G| >= P afterwards and every later neuron of the run takes the same value; if it does not flip,
    G was already past the band (or the first neuron agreed with it) and the same holds. So the run ends
    uniform with the first neuron's new value, and the fields move by gram[c] (value * length - sum).
    """
    p2 = 2 * table.signatures.shape[1]
    gram = table.gram.astype(g.dtype)
    for r, (length, c) in enumerate(zip(table.lengths.tolist(), table.classes.tolist(), strict=True)):
        value = np.sign(2 * g[c] - (p2 - 1) * first[r])
        total = value * length
        g += gram[:, c : c + 1] * (total - sums[r])
        sums[r] = total
        first[r] = value


def class_sums(run_values: np.ndarray, table: RunTable) -> np.ndarray:
    """(C, K) sum of x over each neuron class of K blocks, from per-run sums (R, K)."""
    order = np.argsort(table.classes, kind="stable")
    bounds = np.flatnonzero(np.r_[True, np.diff(table.classes[order]) != 0])
    return np.add.reduceat(run_values[order], bounds, axis=0)


def pattern_overlaps(run_sums: np.ndarray, table: RunTable) -> np.ndarray:
    """(P, K) overlaps m_mu = xi_mu . x of K blocks from their run sums (R, K)."""
    return table.class_signatures.T.astype(run_sums.dtype) @ class_sums(run_sums, table)


def _unstable(g: np.ndarray, first: np.ndarray, table: RunTable) -> np.ndarray:
    """(K,) bool: the run-uniform states (R, K) that a sweep would change, i.e. some run's first neuron
    (hence the run) would flip under the current fields g (C, K). Equivalent to sweeping once more: while
    nothing flips the fields stay put, so the first run that disagrees is the first that changes."""
    p2 = 2 * table.signatures.shape[1]
    return np.any(np.sign(2 * g[table.classes] - (p2 - 1) * first) != first, axis=0)


def settle_runs(sums: np.ndarray, first: np.ndarray, table: RunTable) -> tuple[np.ndarray, int]:
    """Settle K blocks given in run form: sums, first (R, K) integer arrays. Returns the final run values
    (R, K) (every run is uniform after the first sweep) and the number of sweeps that changed the slowest
    block (:func:`settle_literal` needs one more, which changes nothing). After the first sweep, only the
    blocks that :func:`_unstable` flags are gathered and swept again."""
    sums, first = sums.copy(), first.copy()
    g = table.gram.astype(sums.dtype) @ class_sums(sums, table)  # (C, K)
    before = sums.copy()
    _sweep(g, sums, first, table)
    sweeps = int(np.any(sums != before))
    active = np.flatnonzero(_unstable(g, first, table))
    while active.size:
        sweeps += 1
        g_a, sums_a, first_a = g[:, active], sums[:, active], first[:, active]
        _sweep(g_a, sums_a, first_a, table)
        g[:, active], sums[:, active], first[:, active] = g_a, sums_a, first_a
        active = active[_unstable(g_a, first_a, table)]
    return first, sweeps


def settle(states: np.ndarray, table: RunTable) -> tuple[np.ndarray, np.ndarray, int]:
    """The asynchronous raster-order update to a fixed point, in closed form per run, for K blocks at once.

    states: (K, N) int8 in {-1, +1}. Returns the fixed points (K, N) int8 (identical to
    :func:`settle_literal`'s), their overlaps with the patterns (K, P), and the number of sweeps that
    changed the slowest block.
    """
    x = np.asarray(states, dtype=run_dtype(table.block_size))
    sums = np.add.reduceat(x, table.starts, axis=1).T
    first = x[:, table.starts].T
    final, sweeps = settle_runs(sums, first, table)
    overlaps = pattern_overlaps(final * table.lengths[:, None], table)
    return np.repeat(final.T, table.lengths, axis=1).astype(np.int8), overlaps.T, sweeps


def choose_patterns(final_overlaps: np.ndarray, input_overlaps: np.ndarray) -> np.ndarray:
    """The mixture rule: (K,) index of the stored pattern each settled block becomes.

    final_overlaps, input_overlaps: (K, P) overlaps xi_mu . x of the fixed point and of the thresholded
    input. Largest final overlap (= smallest Hamming distance) first; ties to full/empty, then to the
    larger input overlap, then to the lower index. Integer-valued keys, combined exactly in float64.
    """
    k, p = final_overlaps.shape
    span = 2.0 * np.abs(input_overlaps).max(initial=1.0) + 1.0
    key = (2.0 * final_overlaps + _UNIFORM[:p]) * span + input_overlaps
    key = key * p + (p - 1 - np.arange(p))
    return np.argmax(key, axis=1)


# ----------------------------------------------------------------------------------------------------------
# Blocks
# ----------------------------------------------------------------------------------------------------------


def to_blocks(occupied: np.ndarray, b: int) -> tuple[np.ndarray, tuple[int, int]]:
    """Cut an (H, W) bool map into blocks: (K, b*b) int8 states (+1 occupied) in raster order per block,
    and the block grid shape (rows, cols), K = rows * cols. The map is padded at the top and the right to
    a multiple of b by repeating its last row and column."""
    h, w = occupied.shape
    by, bx = -(-h // b), -(-w // b)
    padded = np.pad(occupied, ((0, by * b - h), (0, bx * b - w)), mode="edge")
    states = np.where(padded, 1, -1).astype(np.int8)
    return states.reshape(by, b, bx, b).transpose(0, 2, 1, 3).reshape(by * bx, b * b), (by, bx)


def from_blocks(
    blocks: np.ndarray, grid_shape: tuple[int, int], b: int, shape: tuple[int, int]
) -> np.ndarray:
    """Inverse of :func:`to_blocks`: (K, b*b) block values -> (H, W), the padding cropped off."""
    by, bx = grid_shape
    full = blocks.reshape(by, bx, b, b).transpose(0, 2, 1, 3).reshape(by * b, bx * b)
    return full[: shape[0], : shape[1]]


# ----------------------------------------------------------------------------------------------------------
# The safety rule's two steps
# ----------------------------------------------------------------------------------------------------------


def lone_cells(occupied: np.ndarray, half_side: int) -> np.ndarray:
    """(H, W) bool: the single-cell speckles, occupied cells with no other occupied cell in the square
    of ``half_side`` cells around them (Chebyshev distance; raised to 1, so a speckle is always an
    8-connected component of one cell). No labelling: the 8-neighbour count (a separable 3 x 3 sum)
    finds the candidates, and an integral image counts the square around each candidate only."""
    h, w = occupied.shape
    x = np.pad(occupied, 1).astype(np.int8)
    rows = x[:-2] + x[1:-1] + x[2:]
    around = rows[:, :-2] + rows[:, 1:-1] + rows[:, 2:]  # (H, W) occupied cells in each 3 x 3 square
    r_idx, c_idx = np.nonzero(occupied & (around == 1))
    r = max(half_side, 1)
    if r == 1 or r_idx.size == 0:
        out = np.zeros_like(occupied)
        out[r_idx, c_idx] = True
        return out
    integral = np.zeros((h + 1, w + 1), dtype=np.int32)
    np.cumsum(occupied, axis=0, dtype=np.int32, out=integral[1:, 1:])
    np.cumsum(integral[1:, 1:], axis=1, out=integral[1:, 1:])
    r0, r1 = np.clip(r_idx - r, 0, None), np.minimum(r_idx + r + 1, h)
    c0, c1 = np.clip(c_idx - r, 0, None), np.minimum(c_idx + r + 1, w)
    count = integral[r1, c1] - integral[r0, c1] - integral[r1, c0] + integral[r0, c0]
    alone = count == 1
    out = np.zeros_like(occupied)
    out[r_idx[alone], c_idx[alone]] = True
    return out


def touching(occupied: np.ndarray, sides: int = 1) -> np.ndarray:
    """(H, W) bool: the free cells with an occupied cell on at least ``sides`` of their four edges (1: every
    free cell whose distance to the nearest occupied cell centre is exactly one cell; 2: notches and inner
    corners, not the cells along a straight face). Occupying only such cells moves no point's nearest
    obstacle closer by more than one cell (triangle inequality), so no passage narrows by more than one
    cell on each side. Cells beyond the map's border do not count as occupied."""
    x = np.pad(occupied, 1).astype(np.int8)
    count = x[:-2, 1:-1] + x[2:, 1:-1] + x[1:-1, :-2] + x[1:-1, 2:]
    return (count >= sides) & ~occupied


def _square_erode(mask: np.ndarray, k: int) -> np.ndarray:
    """(H - k + 1, W - k + 1) bool: True where the k x k square with that lower-left cell is all True
    (separable: an AND of k shifted rows, then of k shifted columns)."""
    h, w = mask.shape
    rows = mask[: h - k + 1].copy()
    for d in range(1, k):
        rows &= mask[d : h - k + 1 + d]
    out = rows[:, : w - k + 1].copy()
    for d in range(1, k):
        out &= rows[:, d : w - k + 1 + d]
    return out


def narrow_gaps(occupied: np.ndarray, k: int) -> np.ndarray:
    """(H, W) bool: free cells that no all-free k x k square covers (free gaps narrower than k cells),
    i.e. free & ~opening(free, k x k). The map is padded by repeating its border. k <= 1: none."""
    if k <= 1:
        return np.zeros_like(occupied)
    h, w = occupied.shape
    pad = k - 1  # a square covering a map cell reaches at most k - 1 cells outside the map
    free = np.pad(~occupied, pad, mode="edge")
    fits = _square_erode(free, k)  # fits[i, j]: the square with lower-left (i, j) of `free` is all free
    covered = np.zeros_like(free)
    for dr in range(k):
        for dc in range(k):
            covered[dr : dr + fits.shape[0], dc : dc + fits.shape[1]] |= fits
    return ~occupied & ~covered[pad : pad + h, pad : pad + w]


def small_free_components(occupied: np.ndarray, below_cells: float) -> np.ndarray:
    """(H, W) bool: the cells of 4-connected free components with fewer than ``below_cells`` cells."""
    if below_cells <= 1:
        return np.zeros_like(occupied)
    labels, _ = ndimage.label(~occupied, structure=_FOUR)
    small = np.bincount(labels.ravel()) < below_cells
    small[0] = False
    return small[labels] if small.any() else np.zeros_like(occupied)


# ----------------------------------------------------------------------------------------------------------
# The refiner
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class HopfieldParams:
    """Parameters of the ``hopfield`` refiner.

    block_size: b, cells per block edge; None = the robot's size over the map resolution, rounded
      (2 * max(half_extent) / resolution: 10 at 0.05 m for the 0.5 m robot).
    threshold: occupied when p >= threshold (the paper: 0.1).
    mode: "safe" (the safety rule, default) or "literal" (the paper's block patterns alone: erases walls).
    speckle_cells: 1 = an occupied cell with no occupied 8-neighbour (a single-cell speckle) may be
      removed where the Hopfield map is free; 0 = keep every thresholded cell. Nothing larger is ever
      removed: two cells are already a post or a table leg at 0.05 m.
    speckle_isolation: m; ...but only when no other occupied cell lies within this distance (a square of
      this half-side); None = the robot's size 2 * max(half_extent): a cell closer than that to another
      obstacle is part of a structure the robot could not pass through anyway (a chair's legs, a railing)
      and is kept. 0 = size alone decides.
    block_sides: a cell the Hopfield blocks fill is added only when obstacles of the thresholded map lie on
      at least this many of its four edges (1-4). Any value keeps every free cell's clearance within one
      cell of the thresholded map's; 2 (default) adds notches and inner corners only, so a straight face
      (a door's jamb) keeps its place; 1 adds a one-cell lining wherever a block is filled, and a passage
      then narrows by up to one cell on each side.
    gap_width: m; free cells in gaps at most this wide are filled (the free cells that no free square of
      floor(gap_width / resolution) + 1 cells covers: a hole in a thin wall). Default 0.1 m = 2 cells at
      0.05 m; 0 = never.
    hole_area: m^2; free 4-connected components smaller than this are filled; None = the robot's
      footprint area 4 * half_extent[0] * half_extent[1] (the robot cannot stand in them); 0 = never.
    """

    block_size: int | None = None
    threshold: float = PAPER_THRESHOLD
    mode: Literal["safe", "literal"] = "safe"
    speckle_cells: int = 1
    speckle_isolation: float | None = None
    block_sides: int = 2
    gap_width: float = 0.1
    hole_area: float | None = None

    def __post_init__(self) -> None:
        require(
            self.block_size is None or self.block_size >= 2,
            "block_size",
            f"must be an integer >= 2 (cells), got {self.block_size}",
        )
        require(0.0 < self.threshold <= 1.0, "threshold", f"must be within (0, 1], got {self.threshold}")
        require(
            self.speckle_cells in (0, 1),
            "speckle_cells",
            f"must be 0 (keep every cell) or 1 (isolated single cells; obstacles of 2 cells or more are "
            f"never removed), got {self.speckle_cells}",
        )
        require(
            self.speckle_isolation is None or self.speckle_isolation >= 0.0,
            "speckle_isolation",
            f"must be >= 0 (m) or null, got {self.speckle_isolation}",
        )
        require(
            self.block_sides in (1, 2, 3, 4),
            "block_sides",
            f"must be 1, 2, 3 or 4 (edges of a cell), got {self.block_sides}",
        )
        require(self.gap_width >= 0.0, "gap_width", f"must be >= 0 (m), got {self.gap_width}")
        require(
            self.hole_area is None or self.hole_area >= 0.0,
            "hole_area",
            f"must be >= 0 (m^2) or null, got {self.hole_area}",
        )


@dataclass(frozen=True, eq=False)
class HopfieldResult:
    """Every stage of one refinement, (H, W) bool each (True = occupied) on the input grid's cells.

    thresholded: p >= threshold. hopfield: the block patterns (the literal paper result). removed: speckle
    cells taken out. blocks: cells added because the Hopfield map holds them (safe mode: only free cells
    with obstacles on ``block_sides`` of their edges). gaps: cells added by the narrow-gap rule, holes: by the
    small-free-component rule; filled = gaps | holes. refined: the output.
    block_size: b used (cells). sweeps: asynchronous sweeps of the slowest block (incl. the final one)."""

    thresholded: np.ndarray
    hopfield: np.ndarray
    removed: np.ndarray
    blocks: np.ndarray
    gaps: np.ndarray
    holes: np.ndarray
    refined: np.ndarray
    block_size: int
    sweeps: int

    @property
    def filled(self) -> np.ndarray:
        return self.gaps | self.holes


@dataclass(frozen=True)
class HopfieldRefiner:
    """MapRefiner: the paper's Hopfield block refinement with the safety rule (module docstring)."""

    params: HopfieldParams = HopfieldParams()
    robot: RobotGeometry = RobotGeometry()

    def block_size(self, grid: OccupancyGrid) -> int:
        """b for this grid (cells); BadInput when it is below 2 or larger than the map."""
        b = self.params.block_size
        how = "block_size"
        if b is None:
            size = self.robot.size
            b = int(round(size / grid.resolution))
            how = f"block size {b} (robot size {size:g} m / resolution {grid.resolution:g} m)"
            if b < 2:
                raise BadInput(None, "block_size", f"{how} is below 2 cells: set block_size explicitly")
        if b > grid.height or b > grid.width:
            raise BadInput(
                None,
                "block_size",
                f"{how}: a block of {b} cells is larger than the {grid.width} x {grid.height} map",
            )
        return b

    def refine(self, grid: OccupancyGrid) -> OccupancyGrid:
        """A grid of the same geometry, prob exactly 1.0 (occupied) or 0.0 (free)."""
        return as_binary_grid(grid, self.refine_detailed(grid).refined)

    def refine_detailed(self, grid: OccupancyGrid) -> HopfieldResult:
        """Run every stage and return them all (for figures, tests and measurements)."""
        b = self.block_size(grid)
        occ = threshold_cells(grid, self.params.threshold)
        hop, sweeps = hopfield_blocks(occ, b)
        none = np.zeros_like(occ)
        if self.params.mode == "literal":
            return HopfieldResult(occ, hop, occ & ~hop, hop & ~occ, none, none, hop, b, sweeps)
        removed = self._speckles(occ, grid.resolution) & ~hop
        obstacles = occ & ~removed
        blocks = hop & touching(obstacles, self.params.block_sides)
        kept = obstacles | blocks
        gap_cells = int(math.floor(self.params.gap_width / grid.resolution + 1e-9)) + 1
        gaps = narrow_gaps(kept, gap_cells) & touching(obstacles)
        kept |= gaps
        holes = small_free_components(kept, self._hole_cells(grid.resolution))
        return HopfieldResult(occ, hop, removed, blocks, gaps, holes, kept | holes, b, sweeps)

    def _speckles(self, occupied: np.ndarray, resolution: float) -> np.ndarray:
        """The removable speckle cells of the thresholded map (see HopfieldParams.speckle_cells)."""
        isolation = self.params.speckle_isolation
        if isolation is None:
            isolation = self.robot.size
        if self.params.speckle_cells == 0:
            return np.zeros_like(occupied)
        return lone_cells(occupied, int(math.ceil(isolation / resolution - 1e-9)))

    def _hole_cells(self, resolution: float) -> float:
        """Free components with fewer cells than this are filled (0: none)."""
        hole_area = self.params.hole_area
        if hole_area is None:
            hole_area = 4.0 * self.robot.half_extent[0] * self.robot.half_extent[1]
        return hole_area / resolution**2 - 1e-9 if hole_area > 0 else 0.0


def run_form(occupied: np.ndarray, table: RunTable) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """The blocks of an (H, W) bool map in run form, straight from the map (no per-block copy).

    The map is padded as in :func:`to_blocks`. Returns the run sums and first values, (R, K) each (of
    :func:`run_dtype`)
    (run r = row r // S, segment r % S of a block; K blocks in block-row-major order), and the block grid
    shape (rows, cols). Run sums are sums over one column segment of every block row at once.
    """
    b = table.block_size
    h, w = occupied.shape
    by, bx = -(-h // b), -(-w // b)
    padded = np.pad(occupied, ((0, by * b - h), (0, bx * b - w)), mode="edge")
    x = (padded.astype(run_dtype(b)) * 2 - 1).reshape(by * b, bx, b)
    offsets, lengths = table.segments
    seg_sums = np.stack([_column_sum(x, o, n) for o, n in zip(offsets, lengths, strict=True)], axis=2)

    def runs(a: np.ndarray) -> np.ndarray:
        """(by * b, bx, S) per block row and segment -> (R, K) in run order."""
        return a.reshape(by, b, bx, len(offsets)).transpose(1, 3, 0, 2).reshape(-1, by * bx)

    return runs(seg_sums), runs(x[:, :, offsets]), (by, bx)


def _column_sum(x: np.ndarray, offset: int, length: int) -> np.ndarray:
    """(rows, bx) sum of x[:, :, offset : offset + length] over the last axis, one vector add per column
    (numpy's reduction over a short strided axis is several times slower)."""
    total = x[:, :, offset].copy()
    for j in range(offset + 1, offset + length):
        total += x[:, :, j]
    return total


def hopfield_blocks(occupied: np.ndarray, b: int) -> tuple[np.ndarray, int]:
    """The literal block refinement of an (H, W) bool map: every b x b block settled and mapped to one
    of the six patterns by the mixture rule. Returns the (H, W) bool result and the sweeps of the slowest
    block (the last one changing nothing)."""
    patterns = stored_patterns(b)
    table = RunTable.of(patterns)
    sums, first, grid_shape = run_form(occupied, table)
    input_overlaps = pattern_overlaps(sums, table)
    final, sweeps = settle_runs(sums, first, table)
    final_overlaps = pattern_overlaps(final * table.lengths[:, None].astype(final.dtype), table)
    chosen = choose_patterns(final_overlaps.T, input_overlaps.T)
    blocks = (patterns > 0).reshape(len(patterns), -1)[chosen]
    return from_blocks(blocks, grid_shape, b, occupied.shape), sweeps


def make_hopfield(params: Mapping[str, Any] | None, ctx: ComponentContext | None = None) -> HopfieldRefiner:
    """Registry factory for refiner ``hopfield``; the block size and hole area derive from ctx.robot."""
    robot = ctx.robot if ctx is not None else RobotGeometry()
    return HopfieldRefiner(parse_params(HopfieldParams, params), robot)
