"""Where the constitutive models went: one module per material in `engine.materials` (kept for old imports)."""

from .materials.base import SVD_TRACE_COUNT, svd

__all__ = ["SVD_TRACE_COUNT", "svd"]
