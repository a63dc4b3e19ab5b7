"""Registration of persp's operators with torch's autograd.

With torch >= 2.4 each op is a ``torch.library.custom_op`` in the ``persp`` namespace, with a fake
implementation (shapes only, so that ``torch.compile`` traces through it) and
``register_autograd``; before 2.4, a ``torch.autograd.Function`` with the same forward, context
setup and backward (one definition serves both, so they cannot drift apart).

Each backward pass is an op of its own (:func:`kernel`) taking only tensors and constants: the
context saves tensors (``rast``, ``pos``, ...), never persp objects, so that the autograd
formula traces under ``torch.compile`` too; the backward op finds persp's state (the G-buffer,
the mip chains) from the saved output's memory when it runs.
"""

from __future__ import annotations

from typing import Any, Callable

import torch

#: Whether this torch has ``torch.library.custom_op`` (2.4 and later).
HAS_CUSTOM_OP = hasattr(torch.library, "custom_op") and hasattr(torch.library, "register_autograd")


def kernel(name: str, impl: Callable[..., Any], fake: Callable[..., Any], custom_op: bool = HAS_CUSTOM_OP) -> Callable[..., Any]:
    """The op ``persp::name`` computing ``impl`` without autograd (a backward pass), or ``impl``
    itself without custom ops."""
    if not custom_op:
        return impl
    op = torch.library.custom_op(f"persp::{name}", mutates_args=())(impl)
    op.register_fake(fake)
    return op


def define(
    name: str,
    impl: Callable[..., Any],
    fake: Callable[..., Any],
    setup_context: Callable[[Any, tuple, Any], None],
    backward: Callable[..., tuple],
    custom_op: bool = HAS_CUSTOM_OP,
) -> Callable[..., Any]:
    """The op ``persp::name`` computing ``impl`` (annotated, for the schema), differentiable
    through ``setup_context(ctx, inputs, output)`` and ``backward(ctx, *grads)``."""
    if custom_op:
        op = torch.library.custom_op(f"persp::{name}", mutates_args=())(impl)
        op.register_fake(fake)
        op.register_autograd(backward, setup_context=setup_context)
        return op

    class Function(torch.autograd.Function):
        @staticmethod
        def forward(*args: Any) -> Any:
            return impl(*args)

        @staticmethod
        def setup_context(ctx: Any, inputs: tuple, output: Any) -> None:
            setup_context(ctx, inputs, output)

        @staticmethod
        def backward(ctx: Any, *grads: Any) -> Any:
            return backward(ctx, *grads)

    Function.__name__ = Function.__qualname__ = name
    return Function.apply
