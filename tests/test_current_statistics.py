"""The Gauss-Markov current (Eq. 25) against its closed-form statistics.

Eq. 25, V_c' + mu V_c = w, is integrated by the core with one Euler step per control interval
T and w drawn once per interval (the default `per_step` reading, that of the paper scenarios):

    V_{k+1} = a V_k + T w_k,   a = 1 - mu T,   w_k ~ N(w_mean, w_var) i.i.d.

an AR(1) process. Its stationary statistics in closed form:

    mean      E[V] = T w_mean / (1 - a) = w_mean / mu
    variance  Var[V] = T^2 w_var / (1 - a^2) = T w_var / (mu (2 - mu T))
    autocorr  rho(j) = a^j at a lag of j intervals; at the correlation time j T = 1/mu this is
              (1 - mu T)^(1/(mu T)) -> exp(-1) as T -> 0 (0.366 at T = 0.01 s, mu = 3)

The direction: beta_c ~ N(0, 50 deg^2) drawn each interval, alpha_c = beta_c / 2, and the NED
velocity V_c [cos a_c cos b_c, sin b_c, sin a_c cos b_c] (docs/model.md, Eq. 25's text).

Each tolerance is 4 standard errors of the estimate for the sample size (stated at each check),
so a doubled variance, a halved mu or a wider direction spread fails.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import auvftc
from auvftc import _core

T = 0.01            # s, the control interval of the paper's runs
MU = 3.0            # 1/s (§5.1)
W_MEAN, W_VAR = -1.5, 1.0
BETA_VAR_DEG2 = 50.0
N_STEPS = 200_000   # 2 000 s, 6 000 correlation times
BURN_IN = 1_000     # 10 s = 30 correlation times from V_c(0) = 0


def _draw(**params: float) -> np.ndarray:
    """The core's current (NED, m/s) over N_STEPS intervals (after BURN_IN), the paper's
    parameters unless overridden by ``params`` (CurrentParams fields)."""
    cfg = {"vehicle": auvftc.Fossen6Vehicle.odin().to_dict(),
           "thrusters": auvftc.Thrusters.odin().to_dict(), "eta0": [0.0] * 6, "dt": T,
           "current": {"enabled": True, **params}, "seed": 2017}
    out = _core.open_loop(json.dumps(cfg), np.zeros((N_STEPS + BURN_IN, 8)))
    return np.asarray(out["current"])[BURN_IN:]


@pytest.fixture(scope="module")
def current() -> np.ndarray:
    return _draw()


def _speed(c: np.ndarray) -> np.ndarray:
    """V_c from the velocity: |V_c| with the sign of the north component (cos a cos b > 0)."""
    return np.sign(c[:, 0]) * np.linalg.norm(c, axis=1)


def test_the_current_uses_the_papers_parameters():
    p = auvftc.Current.paper().to_dict()
    assert (p["mu"], p["w_mean"], p["w_var"], p["beta_var_deg2"], p["alpha_ratio"]) == \
        (MU, W_MEAN, W_VAR, BETA_VAR_DEG2, 0.5)


def test_speed_mean_variance_and_correlation_time_match_the_ar1_closed_form(current):
    _check_speed(current)


def _check_speed(current: np.ndarray) -> None:
    """Assert the paper's closed-form statistics of V_c (mu = 3, w ~ N(-1.5, 1), T)."""
    v = _speed(current)
    n = v.size
    a = 1.0 - MU * T
    var = T * T * W_VAR / (1.0 - a * a)
    # mean: SE = sqrt(var / n * (1 + a) / (1 - a)) = 7.5e-4 m/s (n_eff = n (1-a)/(1+a) = 3000)
    se_mean = math.sqrt(var / n * (1 + a) / (1 - a))
    assert abs(v.mean() - W_MEAN / MU) < 4 * se_mean, (v.mean(), W_MEAN / MU, se_mean)
    # variance: SE = var sqrt(2 (1 + a^2) / (n (1 - a^2))) = 1.8 % of var (Bartlett, AR(1))
    se_var = var * math.sqrt(2 * (1 + a * a) / (n * (1 - a * a)))
    assert abs(v.var() - var) < 4 * se_var, (v.var(), var, se_var)
    # autocorrelation at lags 1, 10 and the correlation time 1/mu (33 intervals), and twice it;
    # Bartlett's SE for an AR(1): var(r_j) = [(1+a^2)(1-a^2j)/(1-a^2) - 2 j a^2j] / n
    x = v - v.mean()
    for j in (1, 10, round(1.0 / (MU * T)), 2 * round(1.0 / (MU * T))):
        r = float(np.dot(x[:-j], x[j:]) / np.dot(x, x))
        want = a**j
        se = math.sqrt(((1 + a * a) * (1 - a ** (2 * j)) / (1 - a * a)
                        - 2 * j * a ** (2 * j)) / n)
        assert abs(r - want) < 4 * se + 1e-6, (j, r, want, se)
    # the correlation time itself: the first lag where r < 1/e, against -T / ln(a) = 0.328 s
    # (1/mu = 0.333 s); r's SE 0.01 there and its slope a^j ln(a) = -0.011 per interval make
    # the lag's SE about one interval: 4 intervals of tolerance
    lag = next(j for j in range(1, 200) if np.dot(x[:-j], x[j:]) / np.dot(x, x) < math.exp(-1))
    tau_c = -T / math.log(a)
    assert abs(lag * T - tau_c) <= 4 * T, (lag * T, tau_c)
    assert abs(tau_c - 1.0 / MU) < 0.01


def test_direction_angles_are_gaussian_with_the_papers_variance_and_alpha_half_beta(current):
    _check_direction(current)


def _check_direction(current: np.ndarray) -> None:
    """Assert beta_c ~ N(0, 50 deg^2) i.i.d. and alpha_c = beta_c / 2."""
    v = _speed(current)
    u = current / v[:, None]                      # [cos a cos b, sin b, sin a cos b]
    beta = np.arcsin(np.clip(u[:, 1], -1, 1))
    alpha = np.arctan2(u[:, 2], u[:, 0])
    n = beta.size
    s2 = math.radians(math.sqrt(BETA_VAR_DEG2)) ** 2   # rad^2
    s = math.sqrt(s2)
    # alpha_c = beta_c / 2 at every interval
    np.testing.assert_allclose(alpha, 0.5 * beta, rtol=0, atol=1e-12)
    # beta drawn afresh each interval: mean SE = s / sqrt(n) = 2.8e-4 rad; variance SE =
    # s2 sqrt(2 / n) = 0.32 % of s2; lag-1 autocorrelation SE = 1 / sqrt(n)
    assert abs(beta.mean()) < 4 * s / math.sqrt(n)
    assert abs(beta.var() - s2) < 4 * s2 * math.sqrt(2.0 / n), (beta.var(), s2)
    b0 = beta - beta.mean()
    assert abs(np.dot(b0[:-1], b0[1:]) / np.dot(b0, b0)) < 4 / math.sqrt(n)
    # Gaussian shape: the shares within 1 and 2 standard deviations (binomial SE
    # sqrt(p (1 - p) / n) = 1.0e-3 and 4.8e-4) and the excess kurtosis (SE sqrt(24 / n) = 0.011)
    for k in (1.0, 2.0):
        p = math.erf(k / math.sqrt(2.0))
        share = float(np.mean(np.abs(beta) < k * s))
        assert abs(share - p) < 4 * math.sqrt(p * (1 - p) / n), (k, share, p)
    kurt = float(np.mean(b0**4) / np.mean(b0**2) ** 2 - 3.0)
    assert abs(kurt) < 4 * math.sqrt(24.0 / n), kurt


@pytest.mark.parametrize("wrong,check", [
    ({"w_var": 2.0}, _check_speed),            # variance of w doubled
    ({"mu": 1.5}, _check_speed),               # mu halved
    ({"mu": 1.5, "w_mean": -0.75}, _check_speed),  # mu halved, the mean kept at -0.5 m/s
    ({"w_mean": -1.4}, _check_speed),          # mean of w 7 % off
    ({"beta_var_deg2": 55.0}, _check_direction),   # direction spread +10 % in variance
    ({"alpha_ratio": 0.45}, _check_direction),     # alpha_c = 0.45 beta_c
])
def test_the_checks_reject_a_current_with_a_wrong_parameter(wrong, check):
    """The same checks fail on a current drawn with one parameter off (the core's current
    parameters are options, so no rebuild is needed to show it)."""
    with pytest.raises(AssertionError):
        check(_draw(**wrong))
