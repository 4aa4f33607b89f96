"""The asymmetric expectile-Huber critic loss of QR-MHER and BR-MHER."""

import pytest
import torch

from gcrl_bench.baselines.losses import expectile_huber_loss


def loss(u, rho=0.75, kappa=10.0):
    """The loss of one error u = y - Q."""
    return expectile_huber_loss(torch.zeros(1), torch.tensor([u]), rho, kappa).item()


def test_asymmetric_loss_weights_positive_errors_by_rho():
    assert loss(2.0) == pytest.approx(0.75 * 0.5 * 2.0**2)  # 1.5
    assert loss(-2.0) == pytest.approx(0.25 * 0.5 * 2.0**2)  # 0.5
    # beyond kappa = 10 the Huber part is linear: kappa * (|u| - kappa / 2) = 150
    assert loss(20.0) == pytest.approx(0.75 * 150.0)
    assert loss(-20.0) == pytest.approx(0.25 * 150.0)
    both = expectile_huber_loss(torch.zeros(2), torch.tensor([20.0, -2.0]), 0.75, 10.0).item()
    assert both == pytest.approx((112.5 + 0.5) / 2)  # the mean over the batch


def test_asymmetric_loss_is_weighted_squared_error_for_small_errors():
    q, y = torch.randn(100), torch.randn(100)
    u = y - q
    expected = (torch.where(u > 0, 0.75, 0.25) * 0.5 * u**2).mean()
    torch.testing.assert_close(expectile_huber_loss(q, y, 0.75, 10.0), expected)
    # rho = 0.5 is half the symmetric Huber loss of the other agents
    half = 0.5 * torch.nn.functional.huber_loss(q, 3 * y, delta=10.0)
    torch.testing.assert_close(expectile_huber_loss(q, 3 * y, 0.5, 10.0), half)


def test_asymmetric_loss_is_minimised_at_the_rho_expectile():
    # targets 0 and -1: 0.75 * (0 - q) + 0.25 * (-1 - q) = 0 at q = -0.25
    y = torch.tensor([0.0, -1.0])
    q = torch.full((2,), -0.25, requires_grad=True)
    expectile_huber_loss(q, y, 0.75, 10.0).backward()
    assert q.grad.sum().item() == pytest.approx(0.0, abs=1e-7)
