"""Where the 2D model's compiled kernels are kept, without importing JAX.

``$ROLLNIP_JAX_CACHE``, else ``~/.cache/rollnip/jax`` (an empty variable: no cache).
:mod:`rollnip.fem._jax` points JAX's persistent compilation cache there, and
:mod:`rollnip.fem._compiled` keeps the kernels' executables in its ``executables/``
folder; a study asks :func:`holds_executables` before the first import of JAX, to say
whether its first point will compile them.
"""

from __future__ import annotations

import os
from pathlib import Path


def kernel_cache_dir() -> str:
    """The compilation cache's directory ("" when ``ROLLNIP_JAX_CACHE`` is set empty)."""
    return os.environ.get("ROLLNIP_JAX_CACHE",
                          os.path.join(os.path.expanduser("~"), ".cache", "rollnip", "jax"))


def holds_executables() -> bool:
    """Whether kernels' executables are kept there (any at all: which ones a run needs
    is known only once JAX is imported)."""
    where = kernel_cache_dir()
    if not where:
        return False
    try:
        return any(p.suffix == ".exe" for p in (Path(where) / "executables").iterdir())
    except OSError:
        return False
