"""The slow path behind a flag: ``use_slow_path(model)`` switches every module with a fast inference
path (``fast`` attribute) back to the straightforward computation, for tests and benchmarks that compare the two.

The fast paths compute the same function in another order (sampling before projecting, input-independent work
done once, chunked pair tensors), so outputs agree to float32 rounding (≤ 1e-4 on ``smart_paper``), not bit for bit.
"""

from __future__ import annotations

from torch import nn


def use_slow_path(model: nn.Module, enabled: bool = True) -> nn.Module:
    """Set ``fast = not enabled`` on every submodule that has the flag; returns ``model``."""
    for m in model.modules():
        if hasattr(m, "fast"):
            setattr(m, "fast", not enabled)  # a plain attribute (nn.Module's typed __setattr__ wants a tensor)
    return model
