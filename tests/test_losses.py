"""Tests of ria_core.method.losses on hand-computed examples."""

from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F
from hypothesis import given, settings
from hypothesis import strategies as st

from ria_core.method.losses import dist_loss, gaussian_nll, relation_loss

FAST = settings(max_examples=15, deadline=None)
LN3, LN4 = math.log(3.0), math.log(4.0)

# A 3 x 3 example: contexts 0 and 1 come from one trajectory, context 2 from another.
# Off-diagonal logits are chosen so that sigmoid gives simple fractions:
# sigmoid(0) = 1/2, sigmoid(ln 3) = 3/4, sigmoid(-ln 3) = 1/4, sigmoid(ln 4) = 4/5.
# The diagonal entries (9, -7, 4) are arbitrary: the loss must ignore them.
LOGITS = torch.tensor(
    [
        [9.0, 0.0, LN3],  # p = [., 1/2, 3/4]
        [-LN3, -7.0, LN4],  # p = [1/4, ., 4/5]
        [0.0, LN3, 4.0],  # p = [1/2, 3/4, .]
    ],
    dtype=torch.float64,
)
SAME = torch.tensor([[True, True, False], [True, True, False], [False, False, True]])
W = torch.tensor(
    [[1.0, 0.3, 0.5], [0.3, 1.0, 0.2], [0.5, 0.2, 1.0]],
    dtype=torch.float64,
)


def test_relation_loss_hand_example_without_w():
    # -[y log p + (1 - y) log(1 - p)] for the six ordered pairs i != j:
    expected_terms = [
        -math.log(1 / 2),  # (0, 1) y=1, p=1/2
        -math.log(1 - 3 / 4),  # (0, 2) y=0, p=3/4
        -math.log(1 / 4),  # (1, 0) y=1, p=1/4
        -math.log(1 - 4 / 5),  # (1, 2) y=0, p=4/5
        -math.log(1 - 1 / 2),  # (2, 0) y=0, p=1/2
        -math.log(1 - 3 / 4),  # (2, 1) y=0, p=3/4
    ]
    expected = sum(expected_terms) / 6  # N(N - 1) = 6
    assert expected == pytest.approx(math.log(1280) / 6)  # = (2 ln 2 + 3 ln 4 + ln 5) / 6
    got = relation_loss(LOGITS, SAME)
    assert got.item() == pytest.approx(expected, rel=1e-12)


def test_relation_loss_hand_example_with_w():
    # Eq. 6: -[(y + (1 - y) w) log p + (1 - y)(1 - w) log(1 - p)]; w is irrelevant where y = 1.
    expected_terms = [
        -math.log(1 / 2),  # (0, 1) y=1
        -(0.5 * math.log(3 / 4) + 0.5 * math.log(1 / 4)),  # (0, 2) w=0.5, p=3/4
        -math.log(1 / 4),  # (1, 0) y=1
        -(0.2 * math.log(4 / 5) + 0.8 * math.log(1 / 5)),  # (1, 2) w=0.2, p=4/5
        -(0.5 * math.log(1 / 2) + 0.5 * math.log(1 / 2)),  # (2, 0) w=0.5, p=1/2
        -(0.2 * math.log(3 / 4) + 0.8 * math.log(1 / 4)),  # (2, 1) w=0.2, p=3/4
    ]
    expected = sum(expected_terms) / 6
    got = relation_loss(LOGITS, SAME, W)
    assert got.item() == pytest.approx(expected, rel=1e-12)
    # The weight on same-trajectory pairs does not matter.
    w2 = W.clone()
    w2[0, 1] = w2[1, 0] = 0.0
    assert relation_loss(LOGITS, SAME, w2).item() == pytest.approx(expected, rel=1e-12)
    # w = 0 everywhere is eq. 2.
    torch.testing.assert_close(
        relation_loss(LOGITS, SAME, torch.zeros_like(W)), relation_loss(LOGITS, SAME)
    )


def test_relation_loss_excludes_the_diagonal():
    logits = LOGITS.clone().requires_grad_()
    base = relation_loss(logits, SAME, W)
    changed = LOGITS.clone()
    changed.diagonal().copy_(torch.tensor([-50.0, 30.0, 0.0], dtype=torch.float64))
    torch.testing.assert_close(relation_loss(changed, SAME, W), base)
    base.backward()
    assert torch.equal(logits.grad.diagonal(), torch.zeros(3, dtype=torch.float64))


def test_relation_loss_detaches_w():
    w = W.clone().requires_grad_()
    logits = LOGITS.clone().requires_grad_()
    relation_loss(logits, SAME, w).backward()
    assert w.grad is None and logits.grad is not None


@FAST
@given(n=st.integers(2, 8), seed=st.integers(0, 2**16))
def test_relation_loss_matches_eq6_written_out(n, seed):
    gen = torch.Generator().manual_seed(seed)
    logits = torch.randn(n, n, generator=gen, dtype=torch.float64) * 3
    traj = torch.randint(0, 3, (n,), generator=gen)
    same = traj.unsqueeze(0) == traj.unsqueeze(1)
    w = torch.rand(n, n, generator=gen, dtype=torch.float64)
    y = same.double()
    p = torch.sigmoid(logits)
    terms = (y + (1 - y) * w) * torch.log(p) + (1 - y) * (1 - w) * torch.log(1 - p)
    off = ~torch.eye(n, dtype=torch.bool)
    expected = -terms[off].sum() / (n * (n - 1))
    torch.testing.assert_close(relation_loss(logits, same, w), expected)


def test_relation_loss_is_stable_for_large_logits():
    logits = torch.tensor([[0.0, 200.0], [-200.0, 0.0]])
    same = torch.tensor([[True, False], [False, True]])
    loss = relation_loss(logits, same)
    assert torch.isfinite(loss)
    assert loss.item() == pytest.approx(100.0)  # pair (0, 1): -log(1 - sigmoid(200)) ~ 200


def test_relation_loss_validation():
    with pytest.raises(ValueError, match=r"same must have shape \[3, 3\], got \(2, 2\)"):
        relation_loss(torch.zeros(3, 3), torch.ones(2, 2, dtype=torch.bool))
    with pytest.raises(ValueError, match=r"logits must have shape \[N, N\], got \(3, 2\)"):
        relation_loss(torch.zeros(3, 2), torch.ones(3, 2, dtype=torch.bool))
    with pytest.raises(ValueError, match=r"w must have shape \[3, 3\], got \(3,\)"):
        relation_loss(torch.zeros(3, 3), torch.ones(3, 3, dtype=torch.bool), torch.ones(3))
    with pytest.raises(TypeError, match="bool"):
        relation_loss(torch.zeros(3, 3), torch.ones(3, 3))
    with pytest.raises(ValueError, match="N >= 2"):
        relation_loss(torch.zeros(1, 1), torch.ones(1, 1, dtype=torch.bool))


def test_gaussian_nll_hand_example():
    mean = torch.tensor([[0.0, 1.0], [2.0, -1.0]])
    log_var = torch.tensor([[0.0, math.log(2.0)], [math.log(4.0), 0.0]])
    target = torch.tensor([[1.0, 1.0], [0.0, 1.0]])
    # (mean - target)^2 exp(-log_var) + log_var per element:
    #   (0-1)^2 / 1 + 0 = 1;   (1-1)^2 / 2 + ln 2 = ln 2;
    #   (2-0)^2 / 4 + ln 4 = 1 + ln 4;   (-1-1)^2 / 1 + 0 = 4.
    expected = (1 + math.log(2) + 1 + math.log(4) + 4) / 4
    assert gaussian_nll(mean, log_var, target).item() == pytest.approx(expected, rel=1e-6)
    # It is 2 x the Gaussian NLL minus log(2 pi), per element.
    torch_nll = F.gaussian_nll_loss(mean, target, log_var.exp(), full=True)
    assert gaussian_nll(mean, log_var, target).item() == pytest.approx(
        2 * torch_nll.item() - math.log(2 * math.pi), rel=1e-6
    )


def test_gaussian_nll_broadcasts_target_over_members():
    mean, log_var = torch.randn(3, 4, 2), torch.randn(3, 4, 2)
    target = torch.randn(4, 2)
    torch.testing.assert_close(
        gaussian_nll(mean, log_var, target),
        gaussian_nll(mean, log_var, target.expand(3, -1, -1)),
    )
    with pytest.raises(ValueError, match=r"mean and log_var .* \(3, 4, 2\) and \(3, 4\)"):
        gaussian_nll(mean, log_var[..., 0], target)
    with pytest.raises(ValueError, match=r"target \(4, 3\) must broadcast to mean \(3, 4, 2\)"):
        gaussian_nll(mean, log_var, torch.randn(4, 3))
    with pytest.raises(ValueError, match="must broadcast"):
        gaussian_nll(mean, log_var, torch.randn(2, 3, 4, 2))  # would broadcast the result up


def test_dist_loss_hand_example():
    d = torch.tensor([[100.0, 1.0, 2.0], [3.0, 100.0, 4.0], [5.0, 6.0, 100.0]])
    # Same-trajectory pairs i != j: (0, 1) and (1, 0), so (1 + 3) / 2; the diagonal is ignored.
    assert dist_loss(d, SAME).item() == pytest.approx(2.0)
    same = torch.ones(3, 3, dtype=torch.bool)
    assert dist_loss(d, same).item() == pytest.approx((1 + 2 + 3 + 4 + 5 + 6) / 6)


def test_dist_loss_is_zero_without_positive_pairs_and_keeps_the_graph():
    d = torch.rand(4, 4, requires_grad=True)
    loss = dist_loss(d, torch.eye(4, dtype=torch.bool))
    assert loss.item() == 0.0
    loss.backward()
    assert torch.equal(d.grad, torch.zeros(4, 4))


def test_dist_loss_gradient_only_on_positive_pairs():
    d = torch.rand(3, 3, requires_grad=True)
    dist_loss(d, SAME).backward()
    expected = torch.tensor([[0.0, 0.5, 0.0], [0.5, 0.0, 0.0], [0.0, 0.0, 0.0]])
    torch.testing.assert_close(d.grad, expected)


def test_dist_loss_validation():
    with pytest.raises(ValueError, match=r"same must have shape \[3, 3\], got \(3, 2\)"):
        dist_loss(torch.zeros(3, 3), torch.ones(3, 2, dtype=torch.bool))
    with pytest.raises(TypeError, match="bool"):
        dist_loss(torch.zeros(3, 3), torch.ones(3, 3, dtype=torch.int64))
