"""Belief over the human's following preference alpha_f and error-proneness alpha_e (000
section IV.B and Appendix C, eqs. 24-27).

Both live on W = (0, 0.1, ..., 1). Priors: P[alpha_f = w_i] = b(i; 10, 0.7), P[alpha_e = w_i] = b(i; 10, 0.1).
Update (eq. 24) with Z = 1 and T_x = 1:   b'(y') = eta * sum_y T_y(y, y', a^H) pi^H(y, a^H) b(y).

Bounded memory (Sec. IV.B, after [39]): the human policy pi^H is computed from the counts of the last k = 3
relevant actions (the new one included).

Reading of eqs. 25 and 27 (recorded here because the printed formulas cannot be used literally): as printed,
both branches of eq. 25 (and of eq. 27) are proportional to y, so after normalisation every action would push
the belief the same way and the counts would cancel. We read them as a mixture over the k-step window of
"following" evidence, likely under large y, and "leading" evidence, likely under small y:

  eq. 25:  pi_f(y) = w_lead * (1 - y) + w_follow * y,
           w_lead = (alpha f1 + f3) / (alpha f1 + f2 + f3),  w_follow = f2 / (alpha f1 + f2 + f3)
           F1 = the human assigns a subtask to the robot (leading, weighted by alpha > 1),
           F2 = the human performs a subtask the robot assigned (following),
           F3 = the human refrains from performing a subtask the robot assigned (not following).
  eq. 27:  pi_e(y) = (m1 / (m1 + m2)) * y + (m2 / (m1 + m2)) * (1 - y)
           M1 = an erroneous action, M2 = a correct one, each only if the robot did not assign it to the human
           (a block placed on the robot's assignment, H4, counts as neither; see loop.py).

So three F1 in a row multiply the belief by (1 - y)^3 (toward leading), while a window with balanced evidence
leaves it unchanged: the estimate is sensitive to sustained changes, not to one odd action.
T_y is the identity for alpha_f; for alpha_e it is the skew-normal transition of eq. 26.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum
from functools import lru_cache
from typing import Callable

import numpy as np

GRID = np.round(np.linspace(0.0, 1.0, 11), 10)  # W = (w_0, ..., w_10)


class FollowObs(str, Enum):
    """Human actions that inform alpha_f (Appendix C)."""

    ASSIGN_TO_ROBOT = "F1"  # H2: assigning a subtask to the robot
    PERFORM_ROBOT_ASSIGNMENT = "F2"  # H4: performing a subtask assigned by the robot
    REFRAIN_ROBOT_ASSIGNMENT = "F3"  # H6 (or ignoring): refraining from a subtask assigned by the robot


class ErrorObs(str, Enum):
    """Human actions that inform alpha_e (Appendix C)."""

    ERROR = "M1"  # an erroneous action (wrong block placed, wrong colour assigned to the robot)
    CORRECT = "M2"  # a correct action that the robot did not assign to the human


@dataclass(frozen=True)
class BeliefParams:
    """Constants of the estimator. Paper-given: grid step 0.1, prior binomials (n=10, p=0.7 / p=0.1), k=3.
    Chosen here (the paper gives no values): alpha, sigma, beta_1, beta_2.

    - k = 3: history length (paper, Sec. IV.B).
    - alpha = 2.0: weight of F1 in eq. 25, must be > 1 (paper requires > 1; value *chosen*).
    - sigma = 0.1: scale of the skew-normal transition of eq. 26 (*chosen*: one grid step).
    - beta_1 = 1.0, beta_2 = -1.0: skewness after an error (up) / a correct action (down) (*chosen*).
    - prior_p_follow = 0.7, prior_p_error = 0.1 (paper).
    """

    k: int = 3
    alpha: float = 2.0
    sigma: float = 0.1
    beta_1: float = 1.0
    beta_2: float = -1.0
    prior_p_follow: float = 0.7
    prior_p_error: float = 0.1

    def __post_init__(self) -> None:
        if self.k < 1:
            raise ValueError("k must be >= 1")
        if not self.alpha > 1.0:
            raise ValueError("alpha must be > 1 (eq. 25)")
        if not self.sigma > 0.0:
            raise ValueError("sigma must be > 0")


def binomial_prior(p: float, n: int = 10) -> np.ndarray:
    """b(i; n, p) for i = 0..n."""
    return np.array([math.comb(n, i) * p**i * (1.0 - p) ** (n - i) for i in range(n + 1)], dtype=float)


def _normalised(v: np.ndarray) -> np.ndarray:
    s = float(v.sum())
    if not np.isfinite(s) or s <= 0.0:
        raise ValueError("belief update produced a zero or non-finite mass")
    return v / s


@dataclass(frozen=True, eq=False)
class BeliefState:
    """The robot's belief (two distributions on GRID) and the bounded action histories. Immutable."""

    follow: np.ndarray = field(default_factory=lambda: binomial_prior(0.7))
    error: np.ndarray = field(default_factory=lambda: binomial_prior(0.1))
    follow_history: tuple[FollowObs, ...] = ()
    error_history: tuple[ErrorObs, ...] = ()

    @staticmethod
    def initial(params: BeliefParams | None = None) -> "BeliefState":
        """Algorithm 1 line 1."""
        params = params or BeliefParams()
        return BeliefState(binomial_prior(params.prior_p_follow), binomial_prior(params.prior_p_error))

    @property
    def p_follow(self) -> float:
        """E[alpha_f] (p_f of eq. 12)."""
        return float(self.follow @ GRID)

    @property
    def p_error(self) -> float:
        """E[alpha_e] (p_e of eq. 13)."""
        return float(self.error @ GRID)

    def observe_follow(self, obs: FollowObs | str, params: BeliefParams | None = None) -> "BeliefState":
        """Update alpha_f after one human action of class F1/F2/F3 (eqs. 24-25, T_y = identity)."""
        params = params or BeliefParams()
        obs = FollowObs(obs)
        hist = (self.follow_history + (obs,))[-params.k :]
        lik = follow_likelihood(hist, params)
        return replace(self, follow=_normalised(lik * self.follow), follow_history=hist)

    def observe_error(self, obs: ErrorObs | str, params: BeliefParams | None = None) -> "BeliefState":
        """Update alpha_e after one human action of class M1/M2 (eqs. 24, 26, 27)."""
        params = params or BeliefParams()
        obs = ErrorObs(obs)
        hist = (self.error_history + (obs,))[-params.k :]
        lik = error_likelihood(hist)
        trans = error_transition(obs, params.sigma, params.beta_1, params.beta_2)  # trans[y, y']
        return replace(self, error=_normalised((lik * self.error) @ trans), error_history=hist)

    def observe(
        self,
        follow: FollowObs | str | None = None,
        error: ErrorObs | str | None = None,
        params: BeliefParams | None = None,
    ) -> "BeliefState":
        """Algorithm 1 line 6 for one human action, which may inform either or both variables."""
        b = self
        if follow is not None:
            b = b.observe_follow(follow, params)
        if error is not None:
            b = b.observe_error(error, params)
        return b


def follow_likelihood(history: tuple[FollowObs, ...], params: BeliefParams) -> np.ndarray:
    """pi_f^H(y) on GRID from the window counts (eq. 25, read as explained in the module docstring)."""
    f1 = sum(1 for a in history if a is FollowObs.ASSIGN_TO_ROBOT)
    f2 = sum(1 for a in history if a is FollowObs.PERFORM_ROBOT_ASSIGNMENT)
    f3 = sum(1 for a in history if a is FollowObs.REFRAIN_ROBOT_ASSIGNMENT)
    total = params.alpha * f1 + f2 + f3
    w_follow = f2 / total
    w_lead = (params.alpha * f1 + f3) / total
    return w_lead * (1.0 - GRID) + w_follow * GRID


def error_likelihood(history: tuple[ErrorObs, ...]) -> np.ndarray:
    """pi_e^H(y) on GRID from the window counts (eq. 27, read as explained in the module docstring)."""
    m1 = sum(1 for a in history if a is ErrorObs.ERROR)
    m2 = len(history) - m1
    return (m1 / (m1 + m2)) * GRID + (m2 / (m1 + m2)) * (1.0 - GRID)


def _skewnorm_cdf_factory(loc: float, scale: float, shape: float) -> Callable[[float], float]:
    """CDF of SN(loc, scale^2, shape) by quadrature of 2/scale phi(z) Phi(shape z) (no scipy needed)."""
    zs = np.linspace(-10.0, 10.0, 8001)
    phi = np.exp(-0.5 * zs * zs) / math.sqrt(2.0 * math.pi)
    big_phi = 0.5 * (1.0 + np.array([math.erf(shape * z / math.sqrt(2.0)) for z in zs]))
    pdf = 2.0 * phi * big_phi
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(zs))])
    cdf /= cdf[-1]

    def cdf_at(x: float) -> float:
        if x == math.inf:
            return 1.0
        if x == -math.inf:
            return 0.0
        return float(np.interp((x - loc) / scale, zs, cdf))

    return cdf_at


@lru_cache(maxsize=16)
def _transition_cached(obs: str, sigma: float, beta_1: float, beta_2: float) -> np.ndarray:
    n = len(GRID)
    trans = np.zeros((n, n))
    for iy in range(n):
        if obs == ErrorObs.ERROR.value:
            # eq. 26, a^H in M1: Z ~ SN(g_u(y), sigma^2, beta_1); T = P(y' <= Z < g_u(y')).
            loc = GRID[min(iy + 1, n - 1)]  # g_u(y), clamped at the top of W
            cdf = _skewnorm_cdf_factory(loc, sigma, beta_1)
            for jy in range(n):
                lo = -math.inf if jy == 0 else GRID[jy]  # mass below w_0 goes to w_0
                hi = math.inf if jy == n - 1 else GRID[jy + 1]  # and above w_10 to w_10
                trans[iy, jy] = cdf(hi) - cdf(lo)
        else:
            # eq. 26, a^H in M2: Z ~ SN(g_l(y), sigma^2, beta_2); T = P(g_l(y') <= Z < y').
            loc = GRID[max(iy - 1, 0)]  # g_l(y), clamped at the bottom of W
            cdf = _skewnorm_cdf_factory(loc, sigma, beta_2)
            for jy in range(n):
                lo = -math.inf if jy == 0 else GRID[jy - 1]
                hi = math.inf if jy == n - 1 else GRID[jy]
                trans[iy, jy] = cdf(hi) - cdf(lo)
    trans /= trans.sum(axis=1, keepdims=True)
    trans.setflags(write=False)
    return trans


def error_transition(obs: ErrorObs | str, sigma: float = 0.1, beta_1: float = 1.0, beta_2: float = -1.0) -> np.ndarray:
    """T_y(y, y') of eq. 26 as an 11x11 row-stochastic matrix (rows y, columns y')."""
    return _transition_cached(ErrorObs(obs).value, float(sigma), float(beta_1), float(beta_2))
