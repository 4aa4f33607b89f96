"""ISB and TSB on hand-made episodes."""

import numpy as np
import pytest

from gcrl_bench.bias import bias_summary, shifting_bias, shooting_bias

GAMMA = 0.5


def test_shooting_bias_by_hand():
    q = np.array([[-1.0, -0.8, -0.5, -0.2]])  # Q_0..Q_3, L = 3
    rewards = np.array([[-1.0, -1.0, 0.0]])
    # Q_0 - (r_0 + g r_1 + g^2 r_2 + g^3 Q_3) = -1 - (-1 - 0.5 + 0 + 0.125 * -0.2) = 0.525
    np.testing.assert_allclose(shooting_bias(q, rewards, GAMMA), [0.525])


def test_shifting_bias_by_hand():
    q = np.array([[-1.0, -0.8, -0.5, -0.2], [-2.0, -2.0, -2.0, -1.5]])
    rewards = np.array([[-1.0, -1.0, 0.0], [-1.0, -1.0, -1.0]])
    # Q_L - r_{L-1} / (1 - g): -0.2 - 0 = -0.2 ; -1.5 - (-1 / 0.5) = 0.5
    np.testing.assert_allclose(shifting_bias(q, rewards, GAMMA), [-0.2, 0.5])


def test_summary_splits_successes_and_failures():
    q = np.array([[-1.0, -0.8, -0.5, -0.2], [-2.0, -2.0, -2.0, -1.5]])
    rewards = np.array([[-1.0, -1.0, 0.0], [-1.0, -1.0, -1.0]])
    summary = bias_summary(q, rewards, np.array([1.0, 0.0]), GAMMA)
    isb_failure = -2.0 - (-1 - 0.5 - 0.25 + 0.125 * -1.5)  # -0.0625
    assert summary["isb_success"] == pytest.approx(0.525)
    assert summary["isb_failure"] == pytest.approx(isb_failure)
    assert summary["isb"] == pytest.approx((0.525 + isb_failure) / 2)
    assert summary["isb_abs"] == pytest.approx((0.525 + abs(isb_failure)) / 2)
    assert summary["tsb"] == pytest.approx(0.15) and summary["tsb_abs"] == pytest.approx(0.35)
    none_failed = bias_summary(q[:1], rewards[:1], np.array([1.0]), GAMMA)
    assert none_failed["tsb_failure"] is None and none_failed["tsb_abs_failure"] is None
