"""The networks' ELU: torch's ELU to float32 rounding on the compiled path, torch's own everywhere else."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torch import nn

from gad.env.compiled import HAVE_NUMBA
from gad.rl import activation
from gad.rl.activation import ELU, MIN_VALUES, elu
from gad.rl.networks import mlp

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")


def _inputs(n: int = 64 * 1024) -> torch.Tensor:
    g = torch.Generator().manual_seed(0)
    x = torch.randn(n, generator=g) * 4
    edges = [-1e4, -200.0, -88.0, -87.5, -87.0, -86.9, -20.0, -1.0, -0.5, -1e-3, -1e-7, -1e-30, 0.0, 1e-30, 1e-7, 0.5, 3.0, 1e4]
    x[: len(edges)] = torch.tensor(edges)
    return x.reshape(256, -1)


@needs_numba
def test_compiled_forward_is_torchs_elu_to_float32_rounding():
    x = _inputs()
    got = torch.empty_like(x)
    activation.elu_forward(x.numpy().reshape(-1), got.numpy().reshape(-1))  # the kernel itself, not a fallback
    want = F.elu(x)
    assert (got - want).abs().max() <= 1.2e-7
    pos = x > 0
    assert torch.equal(got[pos], x[pos])  # the positive side is the input, exactly
    assert torch.all(got[~pos] >= -1.0) and torch.all(got[~pos] <= 0.0)
    assert got.flatten()[:6].tolist() == [-1.0] * 6  # far below: -1 (no overflow of the power of two)


@needs_numba
def test_gradients_and_gradients_of_gradients_match_torchs():
    x = _inputs().requires_grad_(True)
    w = torch.randn_like(x)
    for f in (elu, F.elu):
        assert f(x).requires_grad
    (g_got,) = torch.autograd.grad(elu(x), x, w)
    (g_want,) = torch.autograd.grad(F.elu(x), x, w)
    assert (g_got - g_want).abs().max() <= 2e-7 * w.abs().max()

    def penalty_grad(f):  # a gradient penalty's gradient: the backward pass is differentiated again
        (g,) = torch.autograd.grad((f(x) * w).sum(), x, create_graph=True)
        return torch.autograd.grad(g.pow(2).sum(), x)[0]

    want, got = penalty_grad(F.elu), penalty_grad(elu)
    kink = x.detach() == 0  # ELU's second derivative jumps there: torch takes the right side's 0, this the left's 1
    assert (got - want)[~kink].abs().max() <= 1e-5 * want.abs().max()


@needs_numba
def test_a_gradient_penaltys_gradients_are_the_torch_operations_values(monkeypatch):
    torch.manual_seed(0)
    net = mlp([64, 256, 256, 1])  # two ELUs: the first one's incoming gradient depends on the weights too
    x = (torch.randn(64, 64) * 2).requires_grad_(True)
    calls = []
    kernel = activation.elu_grad_backward
    monkeypatch.setattr(activation, "elu_grad_backward", lambda *a: calls.append(1) or kernel(*a))

    def penalty_grads():
        (g,) = torch.autograd.grad(net(x).sum(), x, create_graph=True)
        return torch.autograd.grad(g.pow(2).sum(), [x, *list(net.parameters())[:-1]])  # the output bias: no part

    got = penalty_grads()
    assert len(calls) == 2  # the second derivative of both ELUs ran the compiled kernel
    monkeypatch.setattr(activation._ELUGrad, "apply", activation._grad_by_torch)  # the torch operations instead
    want = penalty_grads()
    assert all(torch.equal(a, b) for a, b in zip(got, want, strict=True))


@needs_numba
def test_third_derivatives_match_torchs():
    x = (_inputs() * 0.25).requires_grad_(True)
    w = torch.randn_like(x)

    def third(f):
        (g,) = torch.autograd.grad((f(x) * w).sum(), x, create_graph=True)
        (h,) = torch.autograd.grad(g.pow(2).sum(), x, create_graph=True)
        return torch.autograd.grad(h.pow(2).sum(), x)[0]

    want, got = third(F.elu), third(elu)
    away = x.detach().abs() > 1e-6  # the kink: torch's and this one's one-sided derivatives differ there
    assert (got - want)[away].abs().max() <= 1e-5 * want.abs().max()


@needs_numba
def test_nan_and_infinities_come_out_as_torchs():
    x = torch.tensor([float("nan"), float("inf"), -float("inf"), -3.0, 2.0] * 1000)
    np.testing.assert_array_equal(elu(x).numpy(), F.elu(x).numpy())  # NaN where torch's ELU has NaN


@needs_numba
def test_large_contiguous_float32_inputs_take_the_compiled_path(monkeypatch):
    calls = []
    forward, backward = activation.elu_forward, activation.elu_backward
    monkeypatch.setattr(activation, "elu_forward", lambda x, out: calls.append("forward") or forward(x, out))
    monkeypatch.setattr(activation, "elu_backward", lambda g, y, out: calls.append("backward") or backward(g, y, out))
    x = _inputs()
    elu(x)
    with torch.no_grad():
        elu(x.clone().requires_grad_(True))  # nothing to differentiate: no autograd record
    with torch.inference_mode():
        elu(x)
    elu(x.requires_grad_(True)).backward(torch.ones_like(x))
    assert calls == ["forward"] * 4 + ["backward"]


@pytest.mark.parametrize(
    "x",
    [
        torch.randn(8, 16),  # small: the call overhead would be most of the work
        torch.randn(256, 64, dtype=torch.float64),
        torch.randn(256, 128).t(),  # not contiguous
    ],
    ids=["small", "float64", "strided"],
)
def test_other_inputs_take_torchs_elu_exactly(x, monkeypatch):
    monkeypatch.setattr(activation, "elu_forward", lambda *a: pytest.fail("compiled path taken"))
    assert torch.equal(elu(x), F.elu(x))


def test_without_numba_the_module_is_torchs_elu(monkeypatch):
    monkeypatch.setattr(activation, "HAVE_NUMBA", False)
    monkeypatch.setattr(activation, "elu_forward", lambda *a: pytest.fail("compiled path taken"))
    x = torch.randn(64, MIN_VALUES // 32)
    assert torch.equal(elu(x), F.elu(x))


def test_networks_use_it_and_keep_their_state_dicts_and_exports():
    net = mlp([20, 256, 8])
    assert isinstance(net[1], ELU)
    assert net.state_dict().keys() == nn.Sequential(nn.Linear(20, 256), nn.ELU(), nn.Linear(256, 8)).state_dict().keys()
    x = torch.randn(64, 20)
    traced = torch.jit.trace(net, x)  # tracing (TorchScript, ONNX) records torch's ELU, not the compiled call
    assert "aten::elu" in str(traced.inlined_graph)
    np.testing.assert_allclose(traced(x).detach().numpy(), net(x).detach().numpy(), atol=1e-6)
