import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.kitting.belief import GRID, BeliefState, BeliefParams, ErrorObs, FollowObs, binomial_prior, error_transition

F1, F2, F3 = FollowObs.ASSIGN_TO_ROBOT, FollowObs.PERFORM_ROBOT_ASSIGNMENT, FollowObs.REFRAIN_ROBOT_ASSIGNMENT
M1, M2 = ErrorObs.ERROR, ErrorObs.CORRECT


def test_priors_means_and_normalisation():
    b = BeliefState.initial()
    assert b.p_follow == pytest.approx(7.0 / 10)
    assert b.p_error == pytest.approx(1.0 / 10)
    assert b.follow.sum() == pytest.approx(1.0) and b.error.sum() == pytest.approx(1.0)
    # b(3; 10, 0.7) by hand
    assert b.follow[3] == pytest.approx(math.comb(10, 3) * 0.7**3 * 0.3**7)


def test_three_assignments_to_robot_move_toward_leading_by_hand():
    b = BeliefState.initial()
    means = [b.p_follow]
    for _ in range(3):
        b = b.observe_follow(F1)
        means.append(b.p_follow)
    assert means[0] > means[1] > means[2] > means[3]
    # every window holds only F1, so each step multiplies by (1 - y): posterior ~ prior * (1 - y)^3
    prior = np.array([math.comb(10, i) * 0.7**i * 0.3 ** (10 - i) for i in range(11)])
    y = np.arange(11) / 10
    post = prior * (1 - y) ** 3
    post /= post.sum()
    np.testing.assert_allclose(b.follow, post, atol=1e-12)
    assert b.p_follow == pytest.approx(float(post @ y))
    assert b.follow_history == (F1, F1, F1)


def test_following_actions_raise_alpha_f_and_refusals_lower_it():
    b = BeliefState.initial()
    assert b.observe_follow(F2).p_follow > b.p_follow
    assert b.observe_follow(F3).p_follow < b.p_follow


def test_bounded_history_balanced_window_leaves_belief_unchanged():
    params = BeliefParams(alpha=2.0, k=3)
    b = BeliefState.initial().observe_follow(F2, params).observe_follow(F2, params)
    before = b.follow.copy()
    # window (F2, F2, F1): w_lead = 2/4, w_follow = 2/4 -> likelihood constant -> no change
    after = b.observe_follow(F1, params)
    np.testing.assert_allclose(after.follow, before, atol=1e-12)
    # only the last k actions are kept
    long = BeliefState.initial()
    for a in (F1, F1, F1, F2, F2):
        long = long.observe_follow(a, params)
    assert long.follow_history == (F1, F2, F2)


def test_misplaced_block_raises_alpha_e_but_does_not_jump():
    b = BeliefState.initial()
    for _ in range(3):
        b = b.observe_error(M2)
    low = b.p_error
    after = b.observe_error(M1)
    assert after.p_error > low
    assert after.p_error < 0.35  # one mistake: a slight rise
    assert float(after.error[GRID >= 0.5].sum()) < 0.05
    # repeated mistakes keep raising it
    worse = after
    for _ in range(3):
        worse = worse.observe_error(M1)
    assert worse.p_error > 0.5
    # and correct actions bring it back down
    assert worse.observe_error(M2).p_error < worse.p_error


def test_error_update_by_hand_with_symmetric_transition():
    """With beta = 0 the transition of eq. 26 uses normal CDFs: check one update fully by hand."""
    params = BeliefParams(beta_1=0.0, beta_2=0.0, sigma=0.1)
    phi = lambda x: 0.5 * (1 + math.erf(x / math.sqrt(2)))  # noqa: E731
    y = [i / 10 for i in range(11)]
    trans = np.zeros((11, 11))
    for i in range(11):
        loc = y[min(i + 1, 10)]
        for j in range(11):
            lo = -math.inf if j == 0 else y[j]
            hi = math.inf if j == 10 else y[j + 1]
            c = lambda x: 0.0 if x == -math.inf else 1.0 if x == math.inf else phi((x - loc) / 0.1)  # noqa: E731
            trans[i, j] = c(hi) - c(lo)
    np.testing.assert_allclose(error_transition(M1, 0.1, 0.0, 0.0), trans, atol=1e-5)
    prior = binomial_prior(0.1)
    expected = (prior * np.array(y)) @ trans  # window (M1,): likelihood y
    expected /= expected.sum()
    got = BeliefState.initial().observe_error(M1, params).error
    np.testing.assert_allclose(got, expected, atol=1e-5)


def test_transitions_are_stochastic_and_shift_in_the_right_direction():
    up, down = error_transition(M1), error_transition(M2)
    np.testing.assert_allclose(up.sum(axis=1), 1.0)
    np.testing.assert_allclose(down.sum(axis=1), 1.0)
    assert all((up[i] @ GRID) > GRID[i] for i in range(10))
    assert all((down[i] @ GRID) < GRID[i] for i in range(1, 11))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([None, F1, F2, F3]), st.sampled_from([None, M1, M2])), max_size=25))
def test_belief_stays_normalised(history):
    b = BeliefState.initial()
    for f, e in history:
        b = b.observe(f, e)
        assert b.follow.sum() == pytest.approx(1.0) and b.error.sum() == pytest.approx(1.0)
        assert (b.follow >= 0).all() and (b.error >= 0).all()
        assert 0.0 <= b.p_follow <= 1.0 and 0.0 <= b.p_error <= 1.0


def test_params_validation():
    with pytest.raises(ValueError):
        BeliefParams(alpha=1.0)
