"""The Hopfield network of the map refinement: patterns, weights, energy, the closed-form update against
the literal one-neuron-at-a-time update, fixed points and the mixture rule."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gridnav_bullet.refine.hopfield import (
    BOTTOM,
    EMPTY,
    FULL,
    LEFT,
    PATTERN_NAMES,
    RIGHT,
    TOP,
    RunTable,
    choose_patterns,
    energy,
    from_blocks,
    hebbian_weights,
    hopfield_blocks,
    settle,
    settle_literal,
    stored_patterns,
    to_blocks,
)

BLOCK_SIZES = st.sampled_from([2, 3, 4, 5, 6, 7, 10, 11])


def random_states(rng: np.random.Generator, k: int, b: int) -> np.ndarray:
    """k blocks of b x b, each with its own occupied share (so near-uniform and mixed blocks occur)."""
    share = rng.random((k, 1))
    return np.where(rng.random((k, b * b)) < share, 1, -1).astype(np.int8)


def literal_pipeline(occupied: np.ndarray, b: int) -> np.ndarray:
    """Oracle for hopfield_blocks: explicit blocks, explicit weights, one neuron at a time."""
    patterns = stored_patterns(b)
    xi = patterns.reshape(6, -1).astype(np.int64)
    states, shape = to_blocks(occupied, b)
    final, _ = settle_literal(states, hebbian_weights(patterns))
    chosen = choose_patterns(final.astype(np.int64) @ xi.T, states.astype(np.int64) @ xi.T)
    return from_blocks((patterns > 0).reshape(6, -1)[chosen], shape, b, occupied.shape)


# --- patterns and weights -------------------------------------------------------------------------------


def test_patterns_are_the_six_of_the_paper_with_row_zero_at_the_bottom():
    p = stored_patterns(10) > 0
    assert p[FULL].all() and not p[EMPTY].any()
    assert p[TOP][5:].all() and not p[TOP][:5].any()  # rows 5..9 = larger y
    assert p[BOTTOM][:5].all() and not p[BOTTOM][5:].any()
    assert p[LEFT][:, :5].all() and not p[LEFT][:, 5:].any()
    assert p[RIGHT][:, 5:].all() and not p[RIGHT][:, :5].any()
    assert PATTERN_NAMES[TOP] == "top"


@pytest.mark.parametrize("b", [2, 4, 10, 16])
def test_even_block_patterns_are_three_orthogonal_pairs_and_weights_have_rank_three(b):
    xi = stored_patterns(b).reshape(6, -1).astype(float)
    assert np.array_equal(xi[EMPTY], -xi[FULL]) and np.array_equal(xi[BOTTOM], -xi[TOP])
    assert np.array_equal(xi[LEFT], -xi[RIGHT])
    pairs = xi[[FULL, TOP, RIGHT]]
    assert np.array_equal(pairs @ pairs.T, b * b * np.eye(3))
    w = hebbian_weights(stored_patterns(b))
    assert np.allclose(w, w.T) and np.all(np.diag(w) == 0)
    assert np.linalg.matrix_rank(w + 6 * np.eye(b * b)) == 3


@pytest.mark.parametrize("b", [3, 5, 11])
def test_odd_block_halves_never_fill_more_than_half(b):
    filled = (stored_patterns(b) > 0).reshape(6, -1).sum(axis=1)
    assert filled[FULL] == b * b and filled[EMPTY] == 0
    assert np.all(filled[2:] == (b // 2) * b)


def test_run_table_runs_are_row_segments_of_one_class():
    for b in (2, 3, 10, 11):
        t = RunTable.of(stored_patterns(b))
        assert t.lengths.sum() == b * b
        assert np.all(t.starts // b == (t.starts + t.lengths - 1) // b)  # a run never crosses a row
        for s, n, sig in zip(t.starts, t.lengths, t.signatures, strict=True):
            assert np.all(t.xi[s : s + n] == sig)
        assert len(t.class_signatures) == (4 if b % 2 == 0 else 9)


# --- dynamics -------------------------------------------------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(b=BLOCK_SIZES, seed=st.integers(0, 2**32 - 1))
def test_energy_never_rises_step_by_step_and_ends_at_a_fixed_point(b, seed):
    rng = np.random.default_rng(seed)
    states = random_states(rng, 12, b)
    w = hebbian_weights(stored_patterns(b))
    trace = [energy(states, w)]
    final, _ = settle_literal(states, w, on_step=lambda x: trace.append(energy(x, w)))
    steps = np.diff(np.array(trace), axis=0)
    assert np.all(steps <= 1e-9)
    h = final.astype(float) @ w
    assert np.all((h == 0) | (np.sign(h) == final))  # no neuron would change


def test_synchronous_updates_with_a_zero_diagonal_can_oscillate():
    """Why the update is asynchronous: the same weights updated all at once flip a checkerboard back
    and forth forever (the literal asynchronous update settles it)."""
    b = 10
    w = hebbian_weights(stored_patterns(b))
    quadrants = np.kron(np.array([[1, -1], [-1, 1]]), np.ones((5, 5))).astype(np.int8).reshape(1, -1)
    once = np.sign(quadrants @ w).astype(np.int8)
    twice = np.sign(once @ w).astype(np.int8)
    assert np.array_equal(once, -quadrants) and np.array_equal(twice, quadrants)
    settled, _ = settle_literal(quadrants, w)
    assert np.all((settled.astype(float) @ w) * settled >= 0)


@settings(max_examples=40, deadline=None)
@given(b=BLOCK_SIZES, seed=st.integers(0, 2**32 - 1))
def test_closed_form_settle_equals_the_literal_update(b, seed):
    rng = np.random.default_rng(seed)
    states = random_states(rng, 40, b)
    expected, expected_sweeps = settle_literal(states, hebbian_weights(stored_patterns(b)))
    got, overlaps, sweeps = settle(states, RunTable.of(stored_patterns(b)))
    assert np.array_equal(got, expected)
    assert sweeps == expected_sweeps
    xi = stored_patterns(b).reshape(6, -1).astype(np.int64)
    assert np.array_equal(overlaps, expected.astype(np.int64) @ xi.T)


@settings(max_examples=20, deadline=None)
@given(
    h=st.integers(10, 47),
    w=st.integers(10, 47),
    b=st.sampled_from([2, 3, 5, 10]),
    share=st.floats(0.05, 0.95),
    seed=st.integers(0, 2**32 - 1),
)
def test_map_level_blocks_equal_the_literal_pipeline(h, w, b, share, seed):
    """hopfield_blocks builds the run sums straight from the padded map; check it against explicit
    blocks and the one-neuron-at-a-time update, on maps whose size is not a multiple of b."""
    occ = np.random.default_rng(seed).random((h, w)) < share
    got, _ = hopfield_blocks(occ, b)
    assert got.shape == occ.shape
    assert np.array_equal(got, literal_pipeline(occ, b))


def test_to_blocks_round_trips_and_pads_by_repeating_the_border():
    occ = np.random.default_rng(1).random((23, 17)) < 0.5
    states, shape = to_blocks(occ, 5)
    assert shape == (5, 4) and states.shape == (20, 25)
    assert np.array_equal(from_blocks(states > 0, shape, 5, occ.shape), occ)
    last = states.reshape(5, 4, 5, 5)[4, 0]  # top block row: map rows 20..24, 23 and 24 are padding
    assert np.array_equal(last[3], last[2]) and np.array_equal(last[4], last[2])


# --- fixed points and the mixture rule ------------------------------------------------------------------


def quadrant_state(b: int, bl: int, br: int, tl: int, tr: int) -> np.ndarray:
    h = b // 2
    q = np.empty((b, b), dtype=np.int8)
    q[:h, :h], q[:h, h:], q[h:, :h], q[h:, h:] = bl, br, tl, tr
    return q.reshape(1, -1)


def test_fixed_points_of_a_ten_block_are_the_quadrant_states_except_checkerboards():
    b = 10
    w = hebbian_weights(stored_patterns(b))
    for signs in itertools.product((-1, 1), repeat=4):
        x = quadrant_state(b, *signs)
        h = x.astype(float) @ w
        stable = bool(np.all(np.sign(h) == x))
        checker = signs in ((1, -1, -1, 1), (-1, 1, 1, -1))
        assert stable == (not checker), signs


def test_every_random_block_settles_in_one_of_the_fourteen_quadrant_states():
    b = 10
    states = random_states(np.random.default_rng(7), 3000, b)
    final, _, _ = settle(states, RunTable.of(stored_patterns(b)))
    allowed = {
        quadrant_state(b, *s).tobytes()
        for s in itertools.product((-1, 1), repeat=4)
        if s not in ((1, -1, -1, 1), (-1, 1, 1, -1))
    }
    assert {row.tobytes() for row in final} <= allowed


@pytest.mark.parametrize(
    ("quadrants", "expected"),
    [
        ((1, 1, 1, -1), FULL),  # L shape, three quadrants: a mixture state -> full
        ((-1, 1, 1, 1), FULL),
        ((1, -1, -1, -1), EMPTY),  # one quadrant: a mixture state -> empty
        ((-1, -1, -1, 1), EMPTY),
        ((-1, -1, 1, 1), TOP),
        ((1, 1, -1, -1), BOTTOM),
        ((1, -1, 1, -1), LEFT),
        ((-1, 1, -1, 1), RIGHT),
        ((1, 1, 1, 1), FULL),
        ((-1, -1, -1, -1), EMPTY),
    ],
)
def test_mixture_rule_maps_every_fixed_point_to_a_stored_pattern(quadrants, expected):
    b = 10
    x = quadrant_state(b, *quadrants)
    xi = stored_patterns(b).reshape(6, -1).astype(np.int64)
    final, overlaps, _ = settle(x, RunTable.of(stored_patterns(b)))
    assert np.array_equal(final, x)  # each of these is already a fixed point
    assert choose_patterns(overlaps, x.astype(np.int64) @ xi.T)[0] == expected


def test_an_l_shaped_block_is_a_mixture_state_of_the_literal_network():
    b = 10
    x = quadrant_state(b, 1, 1, 1, -1)
    final, _ = settle_literal(x, hebbian_weights(stored_patterns(b)))
    patterns = stored_patterns(b).reshape(6, -1)
    assert np.array_equal(final, x)
    assert not any(np.array_equal(final[0], p) for p in patterns)


def test_noisy_patterns_are_recalled():
    b = 10
    rng = np.random.default_rng(3)
    patterns = stored_patterns(b).reshape(6, -1)
    noisy = np.repeat(patterns, 20, axis=0)
    flip = rng.random(noisy.shape) < 0.1
    noisy = np.where(flip, -noisy, noisy).astype(np.int8)
    occ_blocks = noisy > 0
    got, _ = hopfield_blocks(occ_blocks.reshape(120, b, b).reshape(-1, b), b)
    # one block per 10 rows: rebuild the per-block result and compare with the clean pattern
    got_blocks = got.reshape(120, b, b).reshape(120, -1)
    assert np.array_equal(got_blocks, np.repeat(patterns > 0, 20, axis=0))


def test_the_literal_method_erases_thin_walls():
    """The premise of the safety rule (DESIGN.md 1.1): thin walls converge to "fully empty"."""
    b = 10
    for thickness in (1, 2):
        for row in range(b - thickness + 1):
            occ = np.zeros((b, b), dtype=bool)
            occ[row : row + thickness] = True
            assert not hopfield_blocks(occ, b)[0].any(), (thickness, row)
            assert not hopfield_blocks(occ.T, b)[0].any(), (thickness, row)
    middle = np.zeros((b, b), dtype=bool)
    middle[4:7] = True
    assert not hopfield_blocks(middle, b)[0].any()
