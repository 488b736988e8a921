"""JAX set-up for the cover package: float64 and the persistent compilation cache.

Imported first by :mod:`rollnip.cover` (never by the package root, which must
not import JAX). Idempotent.
"""

from __future__ import annotations

import os
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
_CACHE = Path(os.environ.get("ROLLNIP_JAX_CACHE", Path.home() / ".cache" / "rollnip" / "jax"))
try:
    _CACHE.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(_CACHE))
    # same settings as rollnip.fem._jax (both packages share the cache)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
except (OSError, AttributeError):  # read-only home: run without the persistent cache
    pass

__all__ = ["jax"]
