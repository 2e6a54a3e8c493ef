"""FastEncoder: bf16 autocast and channels-last change speed, not results (beyond
rounding), and never what a checkpoint holds."""

from __future__ import annotations

import pytest
import torch

from xirl_core.errors import XirlError
from xirl_core.models import precision as prec
from xirl_core.models.encoders import SmallCNN


def test_outputs_are_fp32_and_close_to_the_plain_encoder():
    torch.manual_seed(0)
    encoder = SmallCNN(embedding_dim=8, width=8, depth=3).eval()
    x = torch.rand(6, 3, 32, 32)
    plain = encoder(x)
    for precision, channels_last, tol in [("fp32", True, 1e-5), ("bf16", True, 0.05)]:
        fast = prec.FastEncoder(encoder, precision, channels_last)
        out = fast(x)
        assert out.dtype == torch.float32 and out.shape == plain.shape
        assert (out - plain).abs().max() <= tol * plain.abs().max()
    assert set(fast.state_dict()) == {f"encoder.{k}" for k in encoder.state_dict()}
    assert fast.embedding_dim == 8


def test_gradients_reach_the_wrapped_encoder_in_bf16():
    encoder = SmallCNN(embedding_dim=4, width=4, depth=2).train()
    prec.FastEncoder(encoder, "bf16", True)(torch.rand(4, 3, 16, 16)).sum().backward()
    grads = [p.grad for p in encoder.parameters()]
    assert all(
        g is not None and g.dtype == torch.float32 and torch.isfinite(g).all() for g in grads
    )


def test_auto_precision_follows_the_hardware(monkeypatch):
    cpu, gpu = torch.device("cpu"), torch.device("cuda")
    monkeypatch.setattr(prec, "cpu_has_bf16_units", lambda: True)
    assert prec.resolve_precision("auto", cpu) == "bf16"
    assert prec.resolve_precision("auto", gpu) == "fp32"  # the reference's arithmetic
    monkeypatch.setattr(prec, "cpu_has_bf16_units", lambda: False)
    assert prec.resolve_precision("auto", cpu) == "fp32"
    assert prec.resolve_precision("bf16", cpu) == "bf16"
    with pytest.raises(XirlError, match="unknown precision 'fp16'"):
        prec.resolve_precision("fp16", cpu)
