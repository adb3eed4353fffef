"""Tests of hybridplan.pareto: hand-worked cases, brute-force references and properties."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridplan.errors import InvalidInput
from hybridplan.optimize.pareto import (
    FuzzySelection,
    Rivals,
    SpreadResult,
    dominance_matrix,
    dominates,
    front_mask,
    fuzzy_select,
    hypervolume_2d,
    hypervolume_trim,
    nondominated_mask,
    relative_gaps,
    spacing,
    spread,
    unique_rows_mask,
    z_membership,
)

SQ2 = math.sqrt(2.0)
SQ3 = math.sqrt(3.0)
SQ5 = math.sqrt(5.0)


# ----------------------------------------------------------------------------------------------
# strategies and independent references
# ----------------------------------------------------------------------------------------------


@st.composite
def populations(draw, max_m: int = 8, k: int = 2):
    """Small integer objectives (many ties) and violations drawn mostly from {0, 1, 2}."""
    m = draw(st.integers(0, max_m))
    F = draw(st.lists(st.lists(st.integers(0, 4), min_size=k, max_size=k), min_size=m, max_size=m))
    CV = draw(st.lists(st.sampled_from([0.0, 0.0, 0.0, 1.0, 2.0, 0.5]), min_size=m, max_size=m))
    return np.array(F, dtype=float).reshape(m, k), np.array(CV, dtype=float)


def _brute_dominates(fa, ca, fb, cb) -> bool:
    """Definition 2 written out literally, one pair at a time."""
    if cb > ca:
        return True
    if ca == 0 and cb == 0:
        no_worse = all(x <= y for x, y in zip(fa, fb))
        better = any(x < y for x, y in zip(fa, fb))
        return no_worse and better
    return False


def _grid_hypervolume(points, ref) -> int:
    """Count unit cells [a, a+1] x [b, b+1] inside the reference box dominated by some point.

    For integer coordinates a cell is inside the union of the boxes [p, ref] iff its lower-left
    corner is weakly dominated by a point and its upper-right corner does not exceed ref.
    """
    count = 0
    for a in range(-1, int(ref[0])):
        for b in range(-1, int(ref[1])):
            if any(p[0] <= a and p[1] <= b for p in points):
                count += 1
    return count


# ----------------------------------------------------------------------------------------------
# dominance
# ----------------------------------------------------------------------------------------------


class TestDominates:
    def test_pareto_among_feasible(self):
        # (1, 2) is no worse in both and better in both than (2, 3).
        assert dominates([1, 2], 0, [2, 3], 0)
        assert not dominates([2, 3], 0, [1, 2], 0)
        # Better in one, equal in the other: still dominance.
        assert dominates([1, 3], 0, [2, 3], 0)

    def test_equal_and_incomparable_feasible(self):
        assert not dominates([1, 2], 0, [1, 2], 0)
        # (1, 3) vs (2, 2): each is better in one objective.
        assert not dominates([1, 3], 0, [2, 2], 0)
        assert not dominates([2, 2], 0, [1, 3], 0)

    def test_infeasible_never_dominates_feasible(self):
        # Excellent objectives do not help an infeasible member.
        assert not dominates([0, 0], 0.1, [5, 5], 0)
        assert dominates([5, 5], 0, [0, 0], 0.1)

    def test_lower_violation_dominates(self):
        assert dominates([9, 9], 0.1, [0, 0], 0.2)
        assert not dominates([0, 0], 0.2, [9, 9], 0.1)

    def test_equal_violation_infeasible_incomparable(self):
        assert not dominates([0, 0], 0.3, [1, 1], 0.3)
        assert not dominates([1, 1], 0.3, [0, 0], 0.3)

    def test_three_objectives(self):
        assert dominates([1, 1, 1], 0, [1, 1, 2], 0)
        assert not dominates([1, 1, 3], 0, [1, 2, 2], 0)

    def test_returns_python_bool(self):
        assert type(dominates([1, 2], 0, [2, 3], 0)) is bool

    def test_mismatched_objectives(self):
        with pytest.raises(InvalidInput, match=r"f_a has shape \(2,\).*f_b has shape \(3,\)"):
            dominates([1, 2], 0, [1, 2, 3], 0)

    def test_negative_violation(self):
        with pytest.raises(InvalidInput, match="cv_b must be >= 0"):
            dominates([1, 2], 0, [1, 2], -1)


class TestDominanceMatrix:
    def test_hand_worked(self):
        F = [[1, 1], [2, 2], [0, 3], [0, 0], [5, 5]]
        CV = [0, 0, 0, 0.5, 0.2]
        # 0 (1,1) dominates 1 (2,2) by Pareto and both infeasible 3, 4 by violation.
        # 1 dominates only the infeasible ones; 2 (0,3) is incomparable with 0 and 1.
        # 4 (cv 0.2) dominates 3 (cv 0.5); 3 dominates nothing.
        expected = np.array(
            [
                [0, 1, 0, 1, 1],
                [0, 0, 0, 1, 1],
                [0, 0, 0, 1, 1],
                [0, 0, 0, 0, 0],
                [0, 0, 0, 1, 0],
            ],
            dtype=bool,
        )
        np.testing.assert_array_equal(dominance_matrix(F, CV), expected)

    def test_empty(self):
        assert dominance_matrix(np.empty((0, 2)), np.empty(0)).shape == (0, 0)

    @given(populations(k=2))
    def test_matches_pairwise_definition(self, pop):
        F, CV = pop
        D = dominance_matrix(F, CV)
        m = len(CV)
        assert D.shape == (m, m) and D.dtype == bool
        for i, j in itertools.product(range(m), repeat=2):
            assert D[i, j] == _brute_dominates(F[i], CV[i], F[j], CV[j])

    @given(populations(k=3))
    def test_strict_partial_order(self, pop):
        F, CV = pop
        D = dominance_matrix(F, CV)
        assert not np.any(np.diag(D))
        assert not np.any(D & D.T)
        # Transitivity: i > j and j > l imply i > l.
        two_step = (D.astype(int) @ D.astype(int)) > 0
        assert not np.any(two_step & ~D)

    @given(populations(k=2))
    def test_infeasible_never_dominates_feasible(self, pop):
        F, CV = pop
        D = dominance_matrix(F, CV)
        infeasible, feasible = CV > 0, CV == 0
        assert not np.any(D[np.ix_(infeasible, feasible)])
        # ... and lower violation always dominates higher violation.
        lower = CV[:, None] < CV[None, :]
        assert np.all(D[lower])

    def test_cv_length_mismatch_message(self):
        with pytest.raises(InvalidInput, match=r"CV must have shape \(3,\).*has shape \(2,\)"):
            dominance_matrix(np.zeros((3, 2)), [0, 0])

    def test_bad_inputs(self):
        with pytest.raises(InvalidInput, match="F must have shape"):
            dominance_matrix([1, 2, 3], [0, 0, 0])
        with pytest.raises(InvalidInput, match="CV must be >= 0"):
            dominance_matrix(np.zeros((2, 2)), [0, -0.1])
        with pytest.raises(InvalidInput, match="F must be finite"):
            dominance_matrix([[0, np.nan], [1, 1]], [0, 0])
        with pytest.raises(InvalidInput, match="at least one objective"):
            dominance_matrix(np.zeros((2, 0)), [0, 0])


class TestNondominatedMask:
    def test_hand_worked(self):
        F = [[1, 3], [2, 2], [3, 1], [2, 3], [0, 0]]
        CV = [0, 0, 0, 0, 1.0]
        # (2,3) is dominated by (1,3) and (2,2); the infeasible (0,0) by every feasible member.
        np.testing.assert_array_equal(nondominated_mask(F, CV), [1, 1, 1, 0, 0])

    def test_duplicates_all_kept(self):
        F = [[1, 2], [1, 2], [2, 1]]
        np.testing.assert_array_equal(nondominated_mask(F, [0, 0, 0]), [1, 1, 1])

    def test_all_infeasible_keeps_least_violating(self):
        F = [[0, 0], [5, 5], [1, 1]]
        np.testing.assert_array_equal(nondominated_mask(F, [0.3, 0.1, 0.1]), [0, 1, 1])

    @given(populations(k=2))
    def test_against_double_loop(self, pop):
        F, CV = pop
        m = len(CV)
        expected = [
            not any(_brute_dominates(F[j], CV[j], F[i], CV[i]) for j in range(m) if j != i)
            for i in range(m)
        ]
        np.testing.assert_array_equal(nondominated_mask(F, CV), np.array(expected, dtype=bool))


class TestFrontMask:
    def test_two_solves_of_one_optimum_count_once(self):
        # The fastest solve found twice, 4e-15 s apart, beside a slower and smoother member.
        F = [[8.4932, 100.0], [8.4932 + 4e-15, 100.0 - 1e-13], [9.0, 50.0]]
        np.testing.assert_array_equal(front_mask(F, [0, 0, 0]), [1, 0, 1])

    def test_a_member_covered_to_rounding_goes(self):
        # Faster by rounding only, and much less smooth: no trade-off, just a worse member.
        F = [[8.0, 10.0], [8.0 - 1e-14, 20.0], [7.0, 30.0]]
        np.testing.assert_array_equal(front_mask(F, [0, 0, 0]), [1, 0, 1])

    def test_exact_duplicates_count_once_and_distinct_members_all_stay(self):
        F = [[1, 2], [1, 2], [2, 1], [1.5, 1.5]]
        np.testing.assert_array_equal(front_mask(F, [0, 0, 0, 0]), [1, 0, 1, 1])

    def test_infeasible_members_of_equal_violation_merge_only_when_equal(self):
        F = [[0, 0], [5, 5], [5, 5 + 1e-14], [1, 1]]
        np.testing.assert_array_equal(front_mask(F, [0.3, 0.1, 0.1, 0.1]), [0, 1, 0, 1])

    def test_zero_tolerance_merges_exact_duplicates_only(self):
        F = [[1, 2], [1, 2], [1 + 1e-15, 2]]
        np.testing.assert_array_equal(front_mask(F, [0, 0, 0], rtol=0.0), [1, 0, 0])
        F = [[1, 2], [1 - 1e-15, 2 + 1e-15]]
        np.testing.assert_array_equal(front_mask(F, [0, 0], rtol=0.0), [1, 1])

    @given(populations(k=2), st.data())
    def test_rounding_noise_never_splits_a_member(self, pop, data):
        """Integer objectives with relative noise far below the tolerance: every distinct
        non-dominated (objectives, violation) of the noiseless population is kept exactly once."""
        F, CV = pop
        noise = data.draw(st.lists(st.floats(-1e-14, 1e-14), min_size=F.size, max_size=F.size))
        noisy = F * (1.0 + np.array(noise).reshape(F.shape))
        kept = front_mask(noisy, CV)
        m = len(CV)
        expected = {
            (*F[i], CV[i])
            for i in range(m)
            if not any(_brute_dominates(F[j], CV[j], F[i], CV[i]) for j in range(m) if j != i)
        }
        found = [(*F[i], CV[i]) for i in np.flatnonzero(kept)]
        assert sorted(found) == sorted(expected)

    def test_rejects_a_negative_tolerance(self):
        with pytest.raises(InvalidInput, match="rtol"):
            front_mask([[1, 2]], [0], rtol=-1.0)


class TestUniqueRowsMask:
    def test_hand_worked(self):
        X = [[1, 2], [3, 4], [1, 2], [3, 4], [5, 6], [1, 2]]
        np.testing.assert_array_equal(unique_rows_mask(X), [1, 1, 0, 0, 1, 0])

    def test_empty(self):
        assert unique_rows_mask(np.empty((0, 3))).shape == (0,)

    @given(st.lists(st.lists(st.integers(0, 2), min_size=3, max_size=3), min_size=0, max_size=12))
    def test_keeps_first_of_each(self, rows):
        X = np.array(rows, dtype=float).reshape(len(rows), 3)
        expected = [all(rows[j] != rows[i] for j in range(i)) for i in range(len(rows))]
        np.testing.assert_array_equal(unique_rows_mask(X), np.array(expected, dtype=bool))

    def test_rejects_1d(self):
        with pytest.raises(InvalidInput, match=r"X_or_F must have shape \(any, any\)"):
            unique_rows_mask([1, 2, 3])


# ----------------------------------------------------------------------------------------------
# spacing, spread, relative gaps
# ----------------------------------------------------------------------------------------------


class TestSpacing:
    def test_evenly_spaced_collinear_is_zero(self):
        F = [[0, 3], [1, 2], [2, 1], [3, 0]]
        assert spacing(F) == 0.0

    @given(
        st.integers(2, 10),
        st.floats(0.01, 100),
        st.floats(-100, 100),
        st.floats(0, 2 * math.pi),
    )
    def test_evenly_spaced_collinear_any_line(self, n, step, offset, angle):
        t = np.arange(n) * step
        F = np.column_stack([offset + t * np.cos(angle), offset + t * np.sin(angle)])
        assert spacing(F) == pytest.approx(0.0, abs=1e-9 * step)

    def test_hand_worked(self):
        # Nearest distances of (0,0), (1,0), (3,0): d = [1, 1, 2], dbar = 4/3,
        # sum of squared deviations = 1/9 + 1/9 + 4/9 = 2/3, SP = sqrt((2/3) / 2) = 1/sqrt(3).
        F = [[0, 0], [1, 0], [3, 0]]
        assert spacing(F) == pytest.approx(1 / SQ3)

    def test_normalized_default_bounds(self):
        # ideal (0, 0), nadir (6, 30) scale the front to (0,0), (1/3,1/3), (1,1), whose nearest
        # distances are (sqrt2/3) * [1, 1, 2]: the previous case scaled, SP = sqrt2 / (3 sqrt3).
        F = [[0, 0], [2, 10], [6, 30]]
        assert spacing(F, normalize=True) == pytest.approx(SQ2 / (3 * SQ3))

    def test_normalized_constant_column_left_unscaled(self):
        # Column 2 is constant (range 0, divided by 1); column 1 becomes 0, 1/3, 1.
        F = [[0, 5], [1, 5], [3, 5]]
        assert spacing(F, normalize=True) == pytest.approx((1 / 3) / SQ3)

    def test_normalized_explicit_bounds(self):
        # ideal (0, 0), nadir (3, 1): x / 3, so SP = (1/3) * (1/sqrt3).
        F = [[0, 0], [1, 0], [3, 0]]
        sp = spacing(F, normalize=True, ideal=[0, 0], nadir=[3, 1])
        assert sp == pytest.approx(1 / (3 * SQ3))

    def test_bounds_ignored_without_normalize(self):
        F = [[0, 0], [1, 0], [3, 0]]
        assert spacing(F, ideal=[0, 0], nadir=[3, 1]) == pytest.approx(1 / SQ3)

    @given(
        st.lists(st.tuples(st.floats(0, 10), st.floats(0, 10)), min_size=2, max_size=8),
        st.floats(0.1, 10),
    )
    def test_normalized_is_scale_invariant(self, pts, c):
        F = np.array(pts)
        assert spacing(F * c, normalize=True) == pytest.approx(
            spacing(F, normalize=True), rel=1e-9, abs=1e-9
        )

    def test_fewer_than_two_is_nan(self):
        assert math.isnan(spacing([[1, 2]]))
        assert math.isnan(spacing(np.empty((0, 2))))

    def test_bad_bounds(self):
        with pytest.raises(InvalidInput, match=r"ideal must have shape \(2,\) but has shape"):
            spacing([[0, 0], [1, 1]], normalize=True, ideal=[0, 0, 0])
        with pytest.raises(InvalidInput, match="nadir must be >= ideal"):
            spacing([[0, 0], [1, 1]], normalize=True, ideal=[0, 2], nadir=[1, 1])


class TestSpread:
    def test_evenly_spaced_without_reference_is_zero(self):
        F = [[2, 1], [0, 3], [3, 0], [1, 2]]  # shuffled on purpose
        res = spread(F)
        assert isinstance(res, SpreadResult)
        assert res.delta == pytest.approx(0.0, abs=1e-15)
        assert (res.d_first, res.d_last, res.with_reference) == (0.0, 0.0, False)

    def test_reference_adds_boundary_terms(self):
        # Extremes (0,3), (3,0) are 1 from the reference extremes (0,4), (4,0); the three gaps
        # are sqrt2, so Delta = (1 + 1 + 0) / (1 + 1 + 3 sqrt2).
        F = [[0, 3], [1, 2], [2, 1], [3, 0]]
        ref = [[2, 2], [4, 0], [0, 4], [1, 3]]
        res = spread(F, reference=ref)
        assert res.with_reference
        assert res.d_first == pytest.approx(1.0)
        assert res.d_last == pytest.approx(1.0)
        assert res.delta == pytest.approx(2 / (2 + 3 * SQ2))

    def test_uneven_hand_worked(self):
        # Sorted (0,2), (1,1), (3,0): gaps sqrt2, sqrt5, dbar = (sqrt2 + sqrt5)/2,
        # sum |d - dbar| = sqrt5 - sqrt2, Delta = (sqrt5 - sqrt2) / (sqrt2 + sqrt5).
        res = spread([[3, 0], [0, 2], [1, 1]])
        assert res.delta == pytest.approx((SQ5 - SQ2) / (SQ2 + SQ5))

    def test_normalize_scales_reference_alike(self):
        # ideal (0,0), nadir (30,60): front -> (0,1), (1/3,2/3), (2/3,1/3), (1,0);
        # reference (0,80), (40,0) -> (0,4/3), (4/3,0): d_f = d_l = 1/3, gaps sqrt2/3,
        # Delta = (2/3) / (2/3 + sqrt2) = 2 / (2 + 3 sqrt2).
        F = [[0, 60], [10, 40], [20, 20], [30, 0]]
        res = spread(F, reference=[[0, 80], [40, 0]], normalize=True)
        assert res.d_first == pytest.approx(1 / 3)
        assert res.d_last == pytest.approx(1 / 3)
        assert res.delta == pytest.approx(2 / (2 + 3 * SQ2))

    @given(st.lists(st.tuples(st.floats(0, 10), st.floats(0, 10)), min_size=2, max_size=8))
    def test_nonnegative_and_order_invariant(self, pts):
        F = np.array(pts)
        res = spread(F)
        if math.isnan(res.delta):
            # Only when all members coincide.
            assert np.all(F == F[0])
            return
        assert res.delta >= 0
        assert spread(F[::-1]).delta == pytest.approx(res.delta, abs=1e-12)

    def test_fewer_than_two_is_nan(self):
        assert math.isnan(spread([[1, 1]]).delta)
        assert spread([[1, 1]], reference=[[0, 2], [2, 0]]).with_reference

    def test_requires_two_objectives(self):
        with pytest.raises(InvalidInput, match=r"F must have shape \(any, 2\) but has shape"):
            spread(np.zeros((2, 3)))
        with pytest.raises(InvalidInput, match="reference"):
            spread(np.zeros((2, 2)), reference=[1, 2])


class TestRelativeGaps:
    def test_hand_worked(self):
        # Gaps sqrt2, sqrt5 (see TestSpread.test_uneven_hand_worked), dbar their mean.
        dbar = (SQ2 + SQ5) / 2
        np.testing.assert_allclose(
            relative_gaps([[1, 1], [3, 0], [0, 2]]), [(SQ2 - dbar) / dbar, (SQ5 - dbar) / dbar]
        )

    def test_even_front_is_zero(self):
        np.testing.assert_allclose(relative_gaps([[0, 2], [1, 1], [2, 0]]), [0, 0], atol=1e-15)

    @given(st.lists(st.tuples(st.floats(0, 10), st.floats(0, 10)), min_size=2, max_size=8))
    def test_sum_to_zero(self, pts):
        g = relative_gaps(np.array(pts))
        assert g.shape == (len(pts) - 1,)
        if not np.any(np.isnan(g)):
            assert g.sum() == pytest.approx(0.0, abs=1e-9)
            assert np.all(g >= -1)

    def test_short_fronts(self):
        assert relative_gaps([[1, 1]]).shape == (0,)
        assert relative_gaps(np.empty((0, 2))).shape == (0,)


# ----------------------------------------------------------------------------------------------
# hypervolume
# ----------------------------------------------------------------------------------------------


class TestHypervolume2d:
    def test_hand_worked(self):
        # Boxes of (1,3), (2,2), (3,1) up to (4,4) have areas 3, 4, 3; pairwise overlaps 2, 1, 2
        # and triple overlap 1, so by inclusion-exclusion 10 - 5 + 1 = 6.
        assert hypervolume_2d([[2, 2], [3, 1], [1, 3]], [4, 4]) == pytest.approx(6.0)

    def test_single_point(self):
        assert hypervolume_2d([[0.5, 1.0]], [2.0, 3.0]) == pytest.approx(1.5 * 2.0)

    def test_points_not_strictly_better_contribute_nothing(self):
        assert hypervolume_2d([[4, 0], [0, 4], [5, 5]], [4, 4]) == 0.0
        assert hypervolume_2d(np.empty((0, 2)), [1, 1]) == 0.0
        assert hypervolume_2d([[1, 1], [4, 0]], [4, 4]) == pytest.approx(9.0)

    @settings(max_examples=200)
    @given(
        st.lists(st.tuples(st.integers(-1, 7), st.integers(-1, 7)), min_size=0, max_size=8),
        st.tuples(st.integers(0, 8), st.integers(0, 8)),
    )
    def test_against_grid_union(self, pts, ref):
        F = np.array(pts, dtype=float).reshape(len(pts), 2)
        assert hypervolume_2d(F, ref) == _grid_hypervolume(pts, ref)

    @given(
        st.lists(st.tuples(st.floats(0, 10), st.floats(0, 10)), min_size=1, max_size=8),
        st.randoms(use_true_random=False),
    )
    def test_invariances(self, pts, rnd):
        F = np.array(pts)
        ref = np.array([10.0, 10.0])
        hv = hypervolume_2d(F, ref)
        order = list(range(len(F)))
        rnd.shuffle(order)
        assert hypervolume_2d(F[order], ref) == pytest.approx(hv)
        assert hypervolume_2d(np.vstack([F, F]), ref) == pytest.approx(hv)
        # Points weakly dominated by an existing point add nothing.
        dominated = F + np.array([[0.0, 0.5], [0.3, 0.0]])[np.arange(len(F)) % 2]
        assert hypervolume_2d(np.vstack([F, dominated]), ref) == pytest.approx(hv)
        # Adding any point never decreases it.
        assert hypervolume_2d(np.vstack([F, [[5.0, 5.0]]]), ref) >= hv - 1e-12

    def test_bad_reference(self):
        with pytest.raises(InvalidInput, match=r"reference must have shape \(2,\) but has shape"):
            hypervolume_2d([[0, 0]], [1, 1, 1])


class TestHypervolumeTrim:
    def test_hand_worked_and_beyond_the_reference(self):
        # Reference (5, 5): exclusive boxes 1 x 1, 1 x 0.5 and 2 x 2.5; the middle one goes first
        # (the ends stay while two or more are kept). Keeping one, nothing is protected: (1, 4)
        # with 2 x 1 goes against (3, 1) with 2 x 3.
        F = np.array([[3.0, 1.0], [1.0, 4.0], [2.0, 3.5]])
        ref = [5.0, 5.0]
        assert hypervolume_trim(F, 2, ref).tolist() == [0, 1]
        assert hypervolume_trim(F, 1, ref).tolist() == [0]
        assert hypervolume_trim(F, 3, ref).tolist() == [0, 1, 2]
        # A member beyond the reference point adds no area and is the first to go, an end too.
        G = np.array([[1.0, 4.0], [6.0, 0.5], [2.0, 3.5], [3.0, 1.0]])
        assert hypervolume_trim(G, 3, ref).tolist() == [0, 2, 3]
        # The ends stay, even the one that adds least: (4.9, 0.9) adds 0.1 x 0.1 about (5, 5),
        # (3, 1) adds 1.9 x 1 and (2, 2) 1 x 2.
        H = np.array([[1.0, 4.0], [2.0, 2.0], [3.0, 1.0], [4.9, 0.9]])
        assert hypervolume_trim(H, 3, ref).tolist() == [0, 1, 3]
        assert hypervolume_trim(H, 2, ref).tolist() == [0, 3]
        with pytest.raises(InvalidInput, match="keep"):
            hypervolume_trim(F, 0, ref)


# ----------------------------------------------------------------------------------------------
# fuzzy membership and selection
# ----------------------------------------------------------------------------------------------


class TestZMembership:
    def test_hand_worked(self):
        # f_a = 2, f_b = 6, width 4: f = 3 -> t = 1/4 -> 1 - 2/16 = 0.875;
        # f = 5 -> t = 3/4 -> 2 (1/4)^2 = 0.125.
        f = [0, 2, 3, 4, 5, 6, 10]
        np.testing.assert_allclose(z_membership(f, 2, 6), [1, 1, 0.875, 0.5, 0.125, 0, 0])

    def test_degenerate_step(self):
        np.testing.assert_array_equal(z_membership([0, 1, 2], 1, 1), [1, 1, 0])

    def test_broadcast_thresholds(self):
        u = z_membership([[2, 2], [4, 3]], [2, 1], [6, 5])
        # Column 2: f_a = 1, f_b = 5, f = 2 -> t = 1/4 -> 0.875; f = 3 -> midpoint -> 0.5.
        np.testing.assert_allclose(u, [[1, 0.875], [0.5, 0.5]])

    def test_scalar_gives_0d(self):
        u = z_membership(4.0, 2.0, 6.0)
        assert isinstance(u, np.ndarray) and u.shape == ()
        assert float(u) == pytest.approx(0.5)

    @given(
        st.floats(-50, 50),
        st.floats(0.01, 50),
        st.lists(st.floats(-200, 200), min_size=2, max_size=30),
    )
    def test_monotone_bounded_continuous_symmetric(self, f_a, width, fs):
        f_b = f_a + width
        f = np.sort(np.array(fs))
        u = z_membership(f, f_a, f_b)
        assert np.all((u >= 0) & (u <= 1))
        assert np.all(np.diff(u) <= 1e-12)
        # Lipschitz with constant 2 / width (the steepest slope, at the midpoint): continuous.
        assert np.all(np.abs(np.diff(u)) <= 2 / width * np.diff(f) + 1e-9)
        # Point symmetry about the midpoint: u(f) + u(f_a + f_b - f) = 1.
        np.testing.assert_allclose(u + z_membership(f_a + f_b - f, f_a, f_b), 1.0, atol=1e-9)

    @given(st.floats(-50, 50), st.floats(0.01, 50))
    def test_endpoints(self, f_a, width):
        f_b = f_a + width
        u = z_membership([f_a, (f_a + f_b) / 2, f_b], f_a, f_b)
        np.testing.assert_allclose(u, [1, 0.5, 0], atol=1e-9)

    def test_bad_thresholds(self):
        with pytest.raises(InvalidInput, match="f_b must be >= f_a"):
            z_membership([1, 2], 3, 1)
        with pytest.raises(InvalidInput, match="broadcast"):
            z_membership([1, 2, 3], [1, 2], [3, 4])


class TestFuzzySelect:
    def test_symmetric_front_picks_middle(self):
        # Thresholds (0, 1) for both objectives. (0,1) and (1,0): 1 + 0 = 1;
        # (0.25, 0.25): t = 1/4 -> 0.875 each, total 1.75. Normalised by 1.75.
        F = [[0, 1], [0.25, 0.25], [1, 0]]
        sel = fuzzy_select(F, [0, 0, 0])
        assert isinstance(sel, FuzzySelection)
        assert sel.index == 1 and sel.success
        np.testing.assert_allclose(sel.membership, [1 / 1.75, 1, 1 / 1.75])
        np.testing.assert_allclose(sel.thresholds, [[0, 1], [0, 1]])

    def test_five_point_symmetric_front_shuffled(self):
        # Middle (0.2, 0.2): 2 (1 - 2 * 0.04) = 1.84; (0.1, 0.4): (1 - 0.02) + (1 - 0.32) = 1.66;
        # extremes: 1.
        F = np.array([[0.4, 0.1], [1, 0], [0.2, 0.2], [0, 1], [0.1, 0.4]])
        sel = fuzzy_select(F, np.zeros(5))
        np.testing.assert_array_equal(F[sel.index], [0.2, 0.2])
        np.testing.assert_allclose(sel.membership, np.array([1.66, 1, 1.84, 1, 1.66]) / 1.84)

    def test_infeasible_excluded_from_choice_and_thresholds(self):
        F = [[0, 1], [0.25, 0.25], [1, 0], [-5, -5]]
        sel = fuzzy_select(F, [0, 0, 0, 0.5])
        assert sel.index == 1
        assert math.isnan(sel.membership[3])
        np.testing.assert_allclose(sel.thresholds, [[0, 1], [0, 1]])
        np.testing.assert_allclose(sel.membership[:3], [1 / 1.75, 1, 1 / 1.75])

    def test_explicit_thresholds(self):
        # Objective 1 in (0, 4): f = 1 -> t = 1/4 -> 0.875, f = 3 -> 0.125;
        # objective 2 in (0, 2): f = 1 -> 0.5, f = 0 -> 1. Totals 1.375, 1.125.
        sel = fuzzy_select([[1, 1], [3, 0]], [0, 0], thresholds=[[0, 4], [0, 2]])
        assert sel.index == 0 and sel.success
        np.testing.assert_allclose(sel.membership, [1, 1.125 / 1.375])

    def test_ties_pick_lowest_index(self):
        sel = fuzzy_select([[1, 0], [0, 1], [0, 1]], [0, 0, 0])
        assert sel.index == 0
        sel = fuzzy_select([[2, 2], [0, 1], [0, 1]], [0, 0, 0])
        assert sel.index == 1

    def test_no_feasible_returns_least_violating(self):
        sel = fuzzy_select([[0, 0], [1, 1], [2, 2], [3, 3]], [0.3, 0.1, 0.1, 0.2])
        assert sel is not None
        assert sel.index == 1 and not sel.success
        assert "no member is feasible" in sel.message
        assert "least-violating" in sel.message
        assert np.all(np.isnan(sel.membership))
        assert sel.thresholds.shape == (2, 2)

    def test_zero_membership_everywhere(self):
        sel = fuzzy_select([[5, 5], [6, 6]], [1.0, 0], thresholds=[[0, 1], [0, 1]])
        assert sel.index == 1 and not sel.success
        assert "zero membership" in sel.message

    @given(populations(k=2, max_m=8))
    def test_never_picks_infeasible_when_feasible_exists(self, pop):
        F, CV = pop
        if len(CV) == 0:
            return
        sel = fuzzy_select(F, CV)
        feasible = CV == 0
        if feasible.any():
            assert feasible[sel.index] and sel.success
            assert np.nanmax(sel.membership) == pytest.approx(1.0)
            assert sel.membership[sel.index] == pytest.approx(1.0)
            assert np.all(np.isnan(sel.membership[~feasible]))
            assert np.all(sel.membership[feasible] >= 0)
        else:
            assert not sel.success and CV[sel.index] == CV.min()

    def test_bad_inputs(self):
        with pytest.raises(InvalidInput, match=r"thresholds must have shape \(2, 2\)"):
            fuzzy_select([[0, 1], [1, 0]], [0, 0], thresholds=[0, 1])
        with pytest.raises(InvalidInput, match="f_a <= f_b"):
            fuzzy_select([[0, 1], [1, 0]], [0, 0], thresholds=[[0, 1], [1, 0]])
        with pytest.raises(InvalidInput, match="at least one member"):
            fuzzy_select(np.empty((0, 2)), np.empty(0))


def test_rivals_beat_a_candidate_whatever_violation_it_turns_out_to_have():
    # Small integer objectives and violations, so ties and equal violations occur often.
    rng = np.random.default_rng(3)
    m, r = 400, 6
    F = rng.integers(0, 4, (m, 2)).astype(float)
    floor = rng.choice([0.0, 0.5, 1.0, 2.0], m)
    rivals = Rivals(
        rng.integers(0, 4, (m, 2)).astype(float),
        rng.choice([0.0, 0.0, 0.5, 1.0, 3.0], m),
        rng.integers(0, 4, (r, 2)).astype(float),
        rng.choice([0.0, 0.0, 1.0], r),
    )
    beaten = rivals.beaten(F, floor)
    assert 0 < beaten.sum() < m
    for i in range(m):
        for cv in (floor[i], floor[i] + 0.25, floor[i] + 1.0, 2.0 * floor[i] + 5.0):
            personal = dominates(rivals.personal_F[i], rivals.personal_CV[i], F[i], cv)
            # Against the repository: the candidate is dominated by some member (Definition 2).
            D = dominance_matrix(
                np.vstack([rivals.repository_F, F[i]]), np.append(rivals.repository_CV, cv)
            )
            repository = bool(D[:r, r].any())
            if beaten[i]:
                assert personal and repository, (i, cv)
            elif cv == floor[i]:
                # Not beaten: at its floor the candidate survives one of the two contests.
                assert not (personal and repository), i
    # take() keeps each candidate's own personal best and everyone's repository.
    part = rivals.take(np.array([5, 2]))
    assert np.array_equal(part.personal_F, rivals.personal_F[[5, 2]])
    assert np.array_equal(part.repository_CV, rivals.repository_CV)
    assert np.array_equal(part.beaten(F[[5, 2]], floor[[5, 2]]), beaten[[5, 2]])
