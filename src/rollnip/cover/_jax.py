"""JAX set-up for the cover package: the FEM stack's (float64, the persistent compilation
cache: :mod:`rollnip.fem._jax`), so both packages share one configuration and one cache.

Imported first by :mod:`rollnip.cover` (never by the package root, which must not import
JAX). Idempotent.
"""

from __future__ import annotations

import jax

from ..fem import _jax as _fem_jax  # noqa: F401  (float64, the compilation cache)

__all__ = ["jax"]
