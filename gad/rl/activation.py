"""ELU, the networks' activation, with a compiled CPU path.

ELU(x) = x for x > 0, exp(x) - 1 otherwise; its derivative is 1 for x > 0 and ELU(x) + 1 otherwise, so the
backward pass needs the output only. On this project's CPUs torch's own ELU costs about as much as the matrix
product before it (its exponential runs at 1-3 ns per value), 16-21 % of a PPO update. :class:`ELU` computes the
exponential of the negative side as 2^k p(r) (k = round(x / ln 2), r = x - k ln 2, ``p`` a degree-7 polynomial of
Cephes' expf, accurate to about 1 ulp), in a loop that numba compiles to packed AVX instructions: 3-5x torch's
ELU forward, with an absolute difference from torch's under 1.2e-7 (tested; about one float32 ulp of the output). It takes
this path for contiguous float32 CPU tensors of at least :data:`MIN_VALUES` values, and torch's ELU everywhere
else: without numba, on another device, in float64, under tracing or export (ONNX, TorchScript) and for small
inputs, where the call overhead would be most of the work. Gradients of gradients (a discriminator's gradient
penalty) are exact: the backward pass is then itself an autograd function of the incoming gradient and the output,
whose own backward is compiled too (for finite outputs, the values of the torch operations ``where(y > 0, g, g * (y +
1))`` it replaces, a zero's sign aside; their ``where`` took about a third of a discriminator step); a third derivative
is built from those torch operations.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from gad.env.compiled import HAVE_NUMBA, njit

MIN_VALUES = 4096
"""Smallest input (values) that takes the compiled path."""

_CHUNK = 512
"""Values per block of the compiled forward pass (its scratch arrays stay in L1)."""

_FASTMATH = {"nsz", "arcp", "contract", "afn"}
"""numba's fast-math flags without ``reassoc``, which would fold the rounding constant's add and subtract, and without
``nnan`` and ``ninf``: a NaN or an infinity comes out as torch's ELU gives it (so a diverging run is still caught)."""


@njit(fastmath=_FASTMATH, cache=True, nogil=True)
def _exp_parts(x: np.ndarray, poly: np.ndarray, pow2_bits: np.ndarray) -> None:  # pragma: no cover - compiled
    """exp(min(x, 0)) = poly * 2^k, with 2^k written as its float32 bit pattern (k >= -126)."""
    for i in range(x.shape[0]):
        v = min(x[i], np.float32(0.0))
        v = max(v, np.float32(-87.0))
        k = (v * np.float32(1.4426950408889634) + np.float32(12582912.0)) - np.float32(12582912.0)  # round(v / ln 2)
        r = v - k * np.float32(0.693359375) - k * np.float32(-2.12194440e-4)  # ln 2 in two parts (Cody-Waite)
        q = np.float32(1.9875691500e-4)
        q = q * r + np.float32(1.3981999507e-3)
        q = q * r + np.float32(8.3334519073e-3)
        q = q * r + np.float32(4.1665795894e-2)
        q = q * r + np.float32(1.6666665459e-1)
        q = q * r + np.float32(5.0000001201e-1)
        poly[i] = q * r * r + r + np.float32(1.0)
        pow2_bits[i] = (np.int32(k) + np.int32(127)) << 23


@njit(fastmath=_FASTMATH, cache=True, nogil=True)
def _select(x: np.ndarray, poly: np.ndarray, pow2: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        v = x[i]
        out[i] = poly[i] * pow2[i] - np.float32(1.0) if v <= np.float32(0.0) else v  # NaN: the identity branch


@njit(fastmath=_FASTMATH, cache=True, nogil=True)
def elu_forward(x: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out = ELU(x); x and out flat float32 arrays of one length."""
    poly = np.empty(_CHUNK, np.float32)
    bits = np.empty(_CHUNK, np.int32)
    pow2 = bits.view(np.float32)
    for s in range(0, x.shape[0], _CHUNK):
        e = min(s + _CHUNK, x.shape[0])
        _exp_parts(x[s:e], poly, bits)
        _select(x[s:e], poly, pow2, out[s:e])


@njit(fastmath=_FASTMATH, cache=True, nogil=True)
def elu_backward(grad: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out = grad * dELU/dx, from the output y = ELU(x): 1 where y > 0, y + 1 elsewhere."""
    for i in range(grad.shape[0]):
        g = grad[i]
        out[i] = g * (y[i] + np.float32(1.0)) if y[i] <= np.float32(0.0) else g


@njit(fastmath=_FASTMATH, cache=True, nogil=True)
def elu_grad_backward(
    gg: np.ndarray, grad: np.ndarray, y: np.ndarray, d_grad: np.ndarray, d_y: np.ndarray
) -> None:  # pragma: no cover - compiled
    """The backward pass of ``grad * dELU/dx`` (:func:`elu_backward`) for its incoming gradient ``gg``: ``d_grad`` =
    gg * dELU/dx, ``d_y`` = gg * grad where y <= 0 (dELU/dx = y + 1 there) and 0 * grad elsewhere (NaN stays NaN)."""
    for i in range(gg.shape[0]):
        neg = y[i] <= np.float32(0.0)
        g = gg[i]
        d_grad[i] = g * (y[i] + np.float32(1.0)) if neg else g
        d_y[i] = (g if neg else np.float32(0.0)) * grad[i]


def _compiled_ok(x: torch.Tensor) -> bool:
    if not HAVE_NUMBA or torch.jit.is_tracing() or torch.onnx.is_in_onnx_export() or torch.compiler.is_compiling():
        return False
    return x.device.type == "cpu" and x.dtype == torch.float32 and x.numel() >= MIN_VALUES and x.is_contiguous()


def _flat(t: torch.Tensor) -> np.ndarray:
    """A contiguous CPU tensor's values as a flat numpy view (no copy)."""
    return t.detach().numpy().reshape(-1)


def _forward(x: torch.Tensor) -> torch.Tensor:
    out = torch.empty_like(x)
    elu_forward(_flat(x), _flat(out))
    return out


class _CompiledELU(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x: torch.Tensor) -> torch.Tensor:  # type: ignore[override]
        y = _forward(x)
        ctx.save_for_backward(y)
        return y

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> torch.Tensor:  # type: ignore[override]
        (y,) = ctx.saved_tensors
        if not _compiled_ok(grad):
            return _grad_by_torch(grad, y)
        if torch.is_grad_enabled():  # a graph of the gradient is wanted (a gradient penalty)
            return _ELUGrad.apply(grad, y)
        return _grad(grad, y)


def _grad_by_torch(grad: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """grad * dELU/dx from the output y, in differentiable torch operations."""
    return torch.where(y > 0, grad, grad * (y + 1.0))


def _grad(g: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    out = torch.empty_like(g)
    elu_backward(_flat(g), _flat(y), _flat(out))
    return out


class _ELUGrad(torch.autograd.Function):
    """grad * dELU/dx as a function of the incoming gradient and the output y (contiguous), for a second derivative."""

    @staticmethod
    def forward(ctx, grad: torch.Tensor, y: torch.Tensor) -> torch.Tensor:  # type: ignore[override]
        ctx.save_for_backward(grad, y)
        return _grad(grad, y)

    @staticmethod
    def backward(ctx, gg: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:  # type: ignore[override]
        grad, y = ctx.saved_tensors
        if torch.is_grad_enabled() or not _compiled_ok(gg):  # a third derivative: differentiable torch operations
            return _grad_by_torch(gg, y), torch.where(y > 0, torch.zeros_like(gg), gg) * grad
        d_grad, d_y = torch.empty_like(gg), torch.empty_like(gg)
        elu_grad_backward(_flat(gg), _flat(grad), _flat(y), _flat(d_grad), _flat(d_y))
        return d_grad, d_y


def elu(x: torch.Tensor) -> torch.Tensor:
    """ELU with alpha 1 (torch's ``F.elu``), on the compiled path where it applies (module doc)."""
    if not _compiled_ok(x):
        return F.elu(x)
    if torch.is_grad_enabled() and x.requires_grad:
        return _CompiledELU.apply(x)
    return _forward(x)


class ELU(nn.Module):
    """``nn.ELU()`` (alpha 1) computed by :func:`elu`; no parameters, so state dicts are unchanged."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return elu(x)
