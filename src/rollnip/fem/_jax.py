"""JAX configuration for the FEM stack (imported first by every ``rollnip.fem`` module).

* float64 everywhere (``jax_enable_x64``): the films are 1e-4 R thin and Newton
  must converge to round-off.
* persistent compilation cache in ``$ROLLNIP_JAX_CACHE`` or
  ``~/.cache/rollnip/jax``: a second process reuses the compiled kernels (and, in its
  ``executables/`` folder, the kernels' executables: :mod:`._compiled`); an empty
  ``ROLLNIP_JAX_CACHE`` runs without either.

This is set here, at import of :mod:`rollnip.fem`, never at the package root:
``import rollnip`` must not import JAX (the lubrication CLI starts fast).
"""

from __future__ import annotations

import os
import sys

import jax

from .._kernel_cache import kernel_cache_dir

jax.config.update("jax_enable_x64", True)

_CACHE = kernel_cache_dir()
CACHE_ENABLED = bool(_CACHE)
if CACHE_ENABLED:
    try:
        os.makedirs(_CACHE, exist_ok=True)
        if not os.access(_CACHE, os.W_OK | os.X_OK):
            raise PermissionError(13, "not writable")
        jax.config.update("jax_compilation_cache_dir", _CACHE)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    except OSError as e:  # a read-only home, a file in the way: run without it
        CACHE_ENABLED = False
        print(f"rollnip: note: kernel cache {_CACHE!r} cannot be used ({e.strerror or e}); "
              "the 2D kernels are compiled afresh in this run (set ROLLNIP_JAX_CACHE to a "
              "writable directory, or to an empty value to silence this)", file=sys.stderr)
    except AttributeError:  # an older JAX without these options: no cache
        CACHE_ENABLED = False

CACHE_DIR = _CACHE
