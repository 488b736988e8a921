"""Compiled kernels kept across processes: a jitted function's executable on disk.

JAX's persistent compilation cache (:mod:`._jax`) skips XLA's compile in a second
process, but that process must still trace every kernel and lower it to StableHLO to
find the compile's key. For the Fig. 5 sweep (coarse mesh) that was 1.2 s of tracing and
0.45 s of lowering over its 10 kernels, against 0.3 s to fetch the compiled code.
:func:`cached_jit` keeps the executable itself (``jax.experimental.serialize_executable``)
under a key known *before* tracing, so a repeat run loads each kernel in milliseconds.

The key is a hash of everything that decides the compiled code:

* the function's identity (:func:`fingerprint`): module, qualified name, byte code,
  defaults and closure values, and the module-level names its code reads (the
  functions it calls, recursively, their tables; a rollnip module or class read as a
  name stands for its module's source); arrays by their bytes;
* the arguments: tree structure, shapes, dtypes and weak types;
* JAX, jaxlib, numpy and scipy versions, the backend's platform version, float64,
  ``XLA_FLAGS``, and the CPU (model and instruction-set flags: an executable is built
  for the host).

An edit to a module a kernel's code reaches compiles that kernel again (once); other
edits do not. A function is cached only when its identity can be stated that way: it
is defined in ``rollnip`` and reaches only plain values (numbers, strings, arrays,
tuples, dicts, dataclasses and other rollnip objects, functions of rollnip, numpy, scipy
and JAX). Anything else (a function defined outside rollnip, an object of unknown type)
makes it an ordinary ``jax.jit`` (:attr:`CachedJit.cached` says which). A kernel must
not read module state that changes at run time: the key holds its value when the kernel
is made.

Entries live in ``<compilation cache>/executables/`` (``$ROLLNIP_JAX_CACHE`` or
``~/.cache/rollnip/jax``; an empty ``ROLLNIP_JAX_CACHE`` turns both caches off), are
written atomically, are read back with ``pickle`` (the directory is the user's own, as
JAX's cache is), and the least recently used are removed once the directory holds more
than :data:`MAX_BYTES`; JAX's own entries beside them (which JAX never removes) the
oldest first beyond :data:`JAX_MAX_BYTES`. An entry that cannot be loaded is compiled
again and replaced. A new executable is written in a thread of its own (not a daemon),
so that the first run goes on solving meanwhile; the process waits for it at exit.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import functools
import hashlib
import os
import pickle
import platform
import tempfile
import threading
import types
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import jax
import numpy as np

from . import _jax

#: the executables directory is pruned to 3/4 of this once it holds more [bytes]
MAX_BYTES = 256 * 2**20
#: JAX's own persistent-cache entries (``*-cache`` files) are pruned likewise [bytes]
JAX_MAX_BYTES = 64 * 2**20

_TRUSTED_MODULES = ("rollnip",)
_NAMED_MODULES = ("rollnip", "builtins", "numpy", "scipy", "jax", "jaxlib", "math",
                  "operator", "functools")


class Opaque(TypeError):
    """An object whose identity :func:`fingerprint` cannot state (it is not cached)."""


def _module_is(module: str | None, prefixes: tuple[str, ...]) -> bool:
    return module is not None and any(module == p or module.startswith(p + ".")
                                      for p in prefixes)


def _tokens(obj: Any, seen: dict[int, int]) -> Iterator[bytes]:
    """The byte tokens of ``obj``'s identity (raises :class:`Opaque`)."""
    if obj is None or obj is Ellipsis or isinstance(obj, bool | int | float | complex | str
                                                    | bytes | slice):
        yield f"{type(obj).__name__}:{obj!r};".encode()
        return
    if isinstance(obj, np.ndarray | np.generic) or isinstance(obj, jax.Array):
        a = np.asarray(obj)
        yield f"array:{a.dtype.str}:{a.shape};".encode()
        yield hashlib.blake2b(np.ascontiguousarray(a).tobytes(), digest_size=16).digest()
        return
    if id(obj) in seen:  # a recursive closure or a shared object: by first position
        yield f"ref:{seen[id(obj)]};".encode()
        return
    seen[id(obj)] = len(seen)
    if isinstance(obj, tuple | list | frozenset | set):
        items = list(obj)
        if isinstance(obj, frozenset | set):
            items = sorted(items, key=lambda v: b"".join(_tokens(v, {})))
        yield f"{type(obj).__name__}:{len(items)}(".encode()
        for v in items:
            yield from _tokens(v, seen)
        yield b")"
    elif isinstance(obj, dict):
        yield f"dict:{len(obj)}(".encode()
        for k in sorted(obj, key=lambda v: b"".join(_tokens(v, {}))):
            yield from _tokens(k, seen)
            yield from _tokens(obj[k], seen)
        yield b")"
    elif isinstance(obj, types.CodeType):
        yield b"code:" + obj.co_code + repr((obj.co_names, obj.co_varnames)).encode()
        for c in obj.co_consts:
            yield from _tokens(c, seen)
    elif isinstance(obj, types.FunctionType) and not _module_is(obj.__module__,
                                                                 _TRUSTED_MODULES):
        if not _module_is(obj.__module__, _NAMED_MODULES):
            raise Opaque(f"function {obj.__qualname__} of module {obj.__module__}")
        yield f"function:{obj.__module__}.{obj.__qualname__};".encode()  # by version
    elif isinstance(obj, types.FunctionType):
        yield f"function:{obj.__module__}.{obj.__qualname__};".encode()
        yield from _tokens(obj.__code__, seen)
        yield from _tokens(obj.__defaults__, seen)
        yield from _tokens(obj.__kwdefaults__, seen)
        for cell in obj.__closure__ or ():
            try:
                value = cell.cell_contents
            except ValueError:  # an empty cell
                yield b"empty-cell;"
                continue
            yield from _tokens(value, seen)
        # the module-level names its code (and the code nested in it) reads: the
        # functions it calls, their tables, the modules it takes attributes of
        names = _global_names(obj.__code__)
        for name in sorted(n for n in names if n in obj.__globals__):
            yield f"global:{name}=".encode()
            yield from _tokens(obj.__globals__[name], seen)
    elif isinstance(obj, types.ModuleType):
        yield f"module:{obj.__name__};".encode()
        if _module_is(obj.__name__, _TRUSTED_MODULES):  # its source (others: versions)
            yield _module_source_digest(obj.__name__).encode()
    elif isinstance(obj, types.MethodType):
        yield b"method:"
        yield from _tokens(obj.__self__, seen)
        yield from _tokens(obj.__func__, seen)
    elif isinstance(obj, functools.partial):
        yield b"partial:"
        yield from _tokens(obj.func, seen)
        yield from _tokens(obj.args, seen)
        yield from _tokens(obj.keywords, seen)
    elif isinstance(obj, type):
        if not _module_is(obj.__module__, _NAMED_MODULES):
            raise Opaque(f"class {obj.__qualname__} of module {obj.__module__}")
        yield f"class:{obj.__module__}.{obj.__qualname__};".encode()
        if _module_is(obj.__module__, _TRUSTED_MODULES):  # its methods: its module's source
            yield _module_source_digest(obj.__module__).encode()
    elif callable(obj) and hasattr(obj, "__wrapped__") and _module_is(
            type(obj).__module__, ("functools", "jax", "jaxlib")):
        # a jax.jit or lru_cache wrapper traces (or returns) what it wraps
        yield f"wrapper:{type(obj).__qualname__};".encode()
        yield from _tokens(obj.__wrapped__, seen)
    elif isinstance(obj, types.BuiltinFunctionType | np.ufunc):
        yield f"builtin:{getattr(obj, '__module__', '')}.{obj.__name__};".encode()
    elif _module_is(type(obj).__module__, _TRUSTED_MODULES):
        # an instance of a rollnip class: its class and its state
        yield from _tokens(type(obj), seen)
        if isinstance(obj, enum.Enum):
            yield f"enum:{obj.name};".encode()
        elif dataclasses.is_dataclass(obj):
            for f in dataclasses.fields(obj):
                yield f.name.encode()
                yield from _tokens(getattr(obj, f.name), seen)
        elif hasattr(obj, "__dict__"):
            yield from _tokens(dict(vars(obj)), seen)
        else:
            raise Opaque(f"instance of {type(obj).__qualname__} without a state to read")
    else:
        raise Opaque(f"object of type {type(obj).__module__}.{type(obj).__qualname__}")


def _global_names(code: types.CodeType) -> set[str]:
    """Every name ``code`` and the code objects nested in it look up (``co_names``)."""
    names = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            names |= _global_names(c)
    return names


@functools.cache
def _module_source_digest(name: str) -> str:
    """Hash of the source file of the rollnip module ``name`` (once a process)."""
    import sys

    path = getattr(sys.modules.get(name), "__file__", None)
    if path is None:
        raise Opaque(f"module {name} without a source file")
    return hashlib.blake2b(Path(path).read_bytes(), digest_size=16).hexdigest()


def fingerprint(obj: Any) -> str:
    """Hex digest of ``obj``'s identity: equal for objects that trace to the same code.

    >>> fingerprint((1, 2.0, "a")) == fingerprint((1, 2.0, "a"))
    True
    >>> fingerprint((1, 2.0)) == fingerprint((1, 2))  # 2.0 and 2 trace differently
    False
    >>> import threading
    >>> fingerprint(threading.Lock())  # an object of unknown type: its identity is not known
    Traceback (most recent call last):
    ...
    rollnip.fem._compiled.Opaque: object of type _thread.lock
    """
    h = hashlib.blake2b(digest_size=20)
    for t in _tokens(obj, {}):
        h.update(t)
    return h.hexdigest()


def _cpu() -> str:
    """The host CPU's model name and instruction-set flags (Linux), else the platform."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor() + platform.machine()
    keep = [line for line in text.splitlines()
            if line.split(":")[0].strip() in ("model name", "flags", "Features")]
    return "\n".join(sorted(set(keep)))


@functools.cache
def environment_digest() -> str:
    """Hash of what an executable is built for: versions, backend, CPU, flags."""
    import jaxlib
    import scipy
    from jax.extend.backend import get_backend

    backend = get_backend()
    parts = [jax.__version__, jaxlib.__version__, np.__version__, scipy.__version__,
             backend.platform,
             backend.platform_version, str(jax.config.read("jax_enable_x64")),
             os.environ.get("XLA_FLAGS", ""), platform.machine(), _cpu()]
    return hashlib.blake2b("\0".join(parts).encode(), digest_size=20).hexdigest()


def executables_dir() -> Path | None:
    """Where executables are kept, or ``None`` when the compilation cache is off."""
    if not _jax.CACHE_ENABLED:
        return None
    return Path(_jax.CACHE_DIR) / "executables"


def _signature(args: tuple[Any, ...]) -> tuple[Any, ...]:
    leaves, tree = jax.tree_util.tree_flatten(args)
    sig: list[Any] = [tree]
    for x in leaves:
        if isinstance(x, bool | int | float | complex):
            sig.append(type(x).__name__)
        else:
            sig.append((np.shape(x), np.dtype(x.dtype).str, bool(getattr(x, "weak_type", 0))))
    return tuple(sig)


def _prune(directory: Path, ending: str = ".exe", limit: int | None = None) -> None:
    """Remove the least recently used files whose names end in ``ending`` once they hold
    more than ``limit`` bytes (default :data:`MAX_BYTES`), down to 3/4 of it."""
    limit = MAX_BYTES if limit is None else limit
    entries = []
    try:
        names = [e for e in directory.iterdir() if e.name.endswith(ending)]
    except OSError:
        return
    for e in names:
        try:  # another process or store thread may have removed it meanwhile
            st = e.stat()
        except OSError:
            continue
        entries.append((st.st_mtime, st.st_size, e))
    total = sum(size for _, size, _ in entries)
    if total <= limit:
        return
    for _, size, path in sorted(entries, key=lambda e: e[0]):
        if total <= 0.75 * limit:
            break
        try:
            path.unlink()
            total -= size
        except OSError:
            pass


def _store(path: Path, compiled: Any, args: tuple[Any, ...]) -> bool:
    """Write ``compiled`` to ``path`` atomically once a copy read back from its bytes has
    run on ``args``; on any failure keep no entry (and return False).

    The copy is run because an executable that came from JAX's own cache serialises
    without its machine code: the copy then fails ("Function ... not found").
    """
    from jax.experimental import serialize_executable as se

    tmp = None
    try:
        payload, in_tree, out_tree = se.serialize(compiled)
        jax.block_until_ready(se.deserialize_and_load(payload, in_tree, out_tree)(*args))
        data = pickle.dumps((payload, in_tree, out_tree))
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
        tmp = None
        _prune(path.parent)
        _prune(path.parent.parent, "-cache", JAX_MAX_BYTES)
        return True
    except Exception:  # noqa: BLE001  (no entry this time; the compiled function runs)
        return False
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


class CachedJit:
    """``jax.jit(f)`` whose executables are kept on disk (module docstring).

    ``identity`` stands for ``f`` in the key when ``f`` itself cannot be fingerprinted
    (e.g. a wrapper around ``jax.vmap``): the caller then promises that ``identity``
    determines the traced code, together with rollnip's source.
    """

    def __init__(self, f: Callable[..., Any], identity: Any = None) -> None:
        self.f = f
        self._jit = jax.jit(f)
        self._compiled: dict[tuple[Any, ...], Any] = {}
        self._lock = threading.Lock()
        #: signatures whose executable this process read from disk / compiled itself
        self.loaded = 0
        self.compiled = 0
        functools.update_wrapper(self, f)
        try:
            self.identity: str | None = fingerprint(f if identity is None else identity)
        except Opaque:
            self.identity = None

    @property
    def cached(self) -> bool:
        """Whether executables of this function are kept across processes."""
        return self.identity is not None and executables_dir() is not None

    def __call__(self, *args: Any) -> Any:
        if not self.cached:
            return self._jit(*args)
        sig = _signature(args)
        compiled = self._compiled.get(sig)
        if compiled is None:
            with self._lock:
                compiled = self._compiled.get(sig)
                if compiled is None:
                    compiled = self._load_or_compile(sig, args)
                    self._compiled[sig] = compiled
        return compiled(*args)

    def _path(self, sig: tuple[Any, ...]) -> Path | None:
        directory = executables_dir()
        if directory is None:
            return None
        key = "\0".join([environment_digest(), str(self.identity), repr(sig)])
        return directory / (hashlib.blake2b(key.encode(), digest_size=20).hexdigest()
                            + ".exe")

    def _load_or_compile(self, sig: tuple[Any, ...], args: tuple[Any, ...]) -> Any:
        from jax.experimental import serialize_executable as se

        path = self._path(sig)
        if path is not None and path.exists():
            try:
                payload, in_tree, out_tree = pickle.loads(path.read_bytes())
                compiled = se.deserialize_and_load(payload, in_tree, out_tree)
                os.utime(path)  # recently used
                self.loaded += 1
                return compiled
            except Exception:  # noqa: BLE001  (a damaged or foreign entry: compile again)
                with contextlib.suppress(OSError):
                    path.unlink()
        self.compiled += 1
        if path is None:
            return self._jit.lower(*args).compile()
        # under a name of the entry's own, so that JAX's cache (keyed by the lowered
        # module, its name included) has it only if its entry outlived this one; then
        # that executable is not kept (_store) and a fresh name compiles it afresh
        compiled = self._compile_as("rollnip_" + path.stem, args)
        threading.Thread(target=self._keep, args=(path, compiled, args), name=_STORE_THREAD,
                         daemon=False).start()
        return compiled

    def _keep(self, path: Path, compiled: Any, args: tuple[Any, ...]) -> None:
        """Store ``compiled`` (in a thread of its own); if its copy does not run, store
        the same code compiled afresh under a name of its own."""
        if not _store(path, compiled, args):
            fresh = self._compile_as(f"rollnip_{path.stem}_{os.urandom(4).hex()}", args)
            _store(path, fresh, args)

    def _compile_as(self, name: str, args: tuple[Any, ...]) -> Any:
        f = self.f

        def named(*a: Any) -> Any:
            return f(*a)
        named.__name__ = named.__qualname__ = name
        return jax.jit(named).lower(*args).compile()


_STORE_THREAD = "rollnip-keep-executable"


def cached_jit(f: Callable[..., Any] | None = None, *, identity: Any = None) -> Any:
    """:class:`CachedJit` of ``f``; usable as a decorator (``@cached_jit``)."""
    if f is None:
        return functools.partial(CachedJit, identity=identity)
    return CachedJit(f, identity)
