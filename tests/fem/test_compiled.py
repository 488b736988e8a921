"""Executables kept across processes (rollnip.fem._compiled): keys, round trips, failures."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from rollnip.fem import _compiled
from rollnip.fem._compiled import Opaque, fingerprint

KERNEL_SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy as np
    import jax, jax.numpy as jnp
    from rollnip.fem._compiled import CachedJit

    def f(u, dofs, w):
        x = u[dofs]
        return jnp.where(x > 0.5, jnp.sin(x), x).sum(axis=1) * w, jnp.max(x, axis=1)

    args = (np.linspace(0.0, 1.0, 100), np.arange(64).reshape(16, 4) % 100, np.ones(16))
    if sys.argv[1] == "plain":
        out, k = jax.jit(f)(*args), None
    else:
        k = CachedJit(f, identity=("a test kernel", 1))
        out = k(*args)
    print(json.dumps({"cached": k is not None and k.cached,
                      "loaded": k.loaded if k else 0, "compiled": k.compiled if k else 0,
                      "out": np.asarray(out[0]).tolist()}))
""")


def _run(script: str, *args: str, cache: str | Path) -> dict:
    env = {**os.environ, "ROLLNIP_JAX_CACHE": str(cache)}
    done = subprocess.run([sys.executable, "-c", script, *args], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_fingerprints_tell_apart_what_traces_differently():
    assert fingerprint((1, 2.0, "a")) == fingerprint((1, 2.0, "a"))
    assert fingerprint((1, 2.0)) != fingerprint((1, 2))
    assert fingerprint(np.arange(3.0)) == fingerprint(np.arange(3.0))
    assert fingerprint(np.arange(3.0)) != fingerprint(np.arange(3))
    assert fingerprint(np.arange(3.0)) != fingerprint(np.arange(3.0) + 1e-16 * 0 + [0, 0, 1e-12])
    assert fingerprint({"b": 1, "a": 2}) == fingerprint({"a": 2, "b": 1})
    # a rollnip function and a closure over different values
    from rollnip.cover._rolling import _surface_kinematics_at
    a, b = _surface_kinematics_at((0.0, 0.5)), _surface_kinematics_at((0.0, 0.25))
    assert a.identity != b.identity
    assert a.identity == _compiled.CachedJit(a.f).identity


def _probe_module(source: str):
    """A module of the rollnip namespace made from ``source`` (its functions are trusted)."""
    import types
    module = types.ModuleType("rollnip._fingerprint_probe")
    exec(compile(textwrap.dedent(source), "<probe>", "exec"), module.__dict__)
    return module


def test_a_key_follows_the_functions_and_tables_the_code_reaches():
    base = "import numpy as np\nTABLE = np.arange(3.0)\n"
    kernel = "def kernel(x):\n    return helper(x) * TABLE\n"
    a = _probe_module(base + "def helper(x):\n    return x + 1\n" + kernel)
    b = _probe_module(base + "def helper(x):\n    return x + 2\n" + kernel)
    c = _probe_module(base.replace("3.0", "4.0") + "def helper(x):\n    return x + 1\n"
                      + kernel)
    same = _probe_module(base + "def helper(x):\n    return x + 1\n" + kernel)
    keys = [fingerprint(m.kernel) for m in (a, b, c, same)]
    assert keys[0] != keys[1] and keys[0] != keys[2] and keys[0] == keys[3]


def test_a_kernel_key_reads_the_modules_its_code_reaches_and_not_the_others(monkeypatch):
    from rollnip.fem._navier_stokes import _VOLUME
    read: list[str] = []
    monkeypatch.setattr(_compiled, "_module_source_digest", lambda n: read.append(n) or n)
    fingerprint(_VOLUME._identity)
    assert {"rollnip.fem._assembly", "rollnip.fem._forms"} <= set(read)
    assert not [n for n in read if n.startswith(("rollnip._cli", "rollnip.studies",
                                                 "rollnip.lubrication"))]


def test_functions_defined_outside_rollnip_are_not_cached():
    with pytest.raises(Opaque, match="test_compiled"):
        fingerprint(lambda x: x)
    k = _compiled.CachedJit(lambda x: x + 1.0)
    assert k.identity is None and not k.cached
    assert float(k(1.0)) == 2.0  # an ordinary jax.jit
    with pytest.raises(Opaque, match="object of type"):
        fingerprint(object())


def test_every_kernel_of_the_models_is_kept_across_processes():
    from rollnip.cover import _laws
    from rollnip.cover._rolling import _KERNEL, _fields_function, law_kernel
    from rollnip.ehl._load import _LOAD_GRAD
    from rollnip.fem._film_split import _surface_base_jac, _surface_jac
    from rollnip.fem._navier_stokes import _EDGE, _VOLUME

    laws = [_laws.Christensen, _laws.NeoHookean, _laws.MooneyRivlin]
    kernels = [_VOLUME, _EDGE, _KERNEL, *(law_kernel(c) for c in laws)]
    jitted = [f for k in kernels for f in (k._jit_res, k._jit_vj, k._jit_vj_ad)]
    jitted += [_LOAD_GRAD, _surface_jac, _surface_base_jac,
               _fields_function(_laws.NeoHookean(1.0))]
    names = [getattr(f, "__qualname__", repr(f)) for f in jitted if f.identity is None]
    assert not names, f"kernels whose identity cannot be stated: {names}"
    if _compiled.executables_dir() is not None:
        assert all(f.cached for f in jitted)
    # the laws' kernels are told apart
    assert len({law_kernel(c)._jit_vj.identity for c in laws}) == len(laws)


def test_an_executable_written_after_a_jax_cache_hit_runs_in_a_new_process(tmp_path):
    """JAX's cache hands back executables that serialise without their machine code; the
    kept ones are compiled under their own name (else the third process fails:
    "Function ... not found")."""
    plain = _run(KERNEL_SCRIPT, "plain", cache=tmp_path)        # fills JAX's cache
    first = _run(KERNEL_SCRIPT, "cached", cache=tmp_path)       # the same code: compiled
    second = _run(KERNEL_SCRIPT, "cached", cache=tmp_path)      # reads the executable
    assert first["cached"] and (first["compiled"], first["loaded"]) == (1, 0)
    assert (second["compiled"], second["loaded"]) == (0, 1)
    assert second["out"] == first["out"] == plain["out"]


def test_a_lost_entry_is_compiled_afresh_though_jax_cache_still_has_it(tmp_path):
    first = _run(KERNEL_SCRIPT, "cached", cache=tmp_path)
    (entry,) = (tmp_path / "executables").glob("*.exe")
    entry.unlink()  # JAX's entry of the same name stays: its executable cannot be kept
    second = _run(KERNEL_SCRIPT, "cached", cache=tmp_path)
    assert entry.exists()
    third = _run(KERNEL_SCRIPT, "cached", cache=tmp_path)
    assert (second["compiled"], third["compiled"], third["loaded"]) == (1, 0, 1)
    assert first["out"] == second["out"] == third["out"]


def test_a_damaged_entry_is_compiled_again_and_replaced(tmp_path):
    first = _run(KERNEL_SCRIPT, "cached", cache=tmp_path)
    (entry,) = (tmp_path / "executables").glob("*.exe")
    entry.write_bytes(b"not an executable")
    again = _run(KERNEL_SCRIPT, "cached", cache=tmp_path)
    assert (again["compiled"], again["loaded"]) == (1, 0)
    assert again["out"] == first["out"]
    assert entry.stat().st_size > 1000
    assert (_run(KERNEL_SCRIPT, "cached", cache=tmp_path)["loaded"]) == 1


def test_an_empty_cache_variable_turns_the_executables_off(tmp_path):
    off = _run(KERNEL_SCRIPT, "cached", cache="")
    assert not off["cached"] and off["compiled"] == 0
    assert off["out"] == _run(KERNEL_SCRIPT, "plain", cache=tmp_path)["out"]


def test_the_least_recently_used_entries_go_once_the_directory_is_full(tmp_path, monkeypatch):
    for i in range(8):
        p = tmp_path / f"{i}.exe"
        p.write_bytes(b"x" * 100)
        os.utime(p, (1000 + i, 1000 + i))
    (tmp_path / "other.txt").write_bytes(b"y" * 10_000)  # not an entry: left alone
    (tmp_path / "gone.exe").symlink_to(tmp_path / "nowhere")  # removed while listed
    monkeypatch.setattr(_compiled, "MAX_BYTES", 700)
    _compiled._prune(tmp_path)
    left = sorted(p.name for p in tmp_path.glob("[0-9].exe"))
    assert left == [f"{i}.exe" for i in range(3, 8)]  # down to 3/4 of 700 bytes
    assert (tmp_path / "other.txt").exists()
    for i in range(4):  # JAX's own entries, under their own limit
        p = tmp_path / f"jit_f{i}-cache"
        p.write_bytes(b"z" * 100)
        os.utime(p, (2000 + i, 2000 + i))
    _compiled._prune(tmp_path, "-cache", 300)
    assert sorted(p.name for p in tmp_path.glob("*-cache")) == ["jit_f2-cache", "jit_f3-cache"]
    assert len(list(tmp_path.glob("[0-9].exe"))) == 5


RIGID_SCRIPT = textwrap.dedent("""
    import json
    import rollnip
    from rollnip.fem._navier_stokes import _EDGE, _VOLUME

    case = rollnip.Case(model="fem", cover="rigid", h0=1e-3, numerics={"mesh": "coarse"})
    r = rollnip.solve(case)
    ks = [f for k in (_VOLUME, _EDGE) for f in (k._jit_res, k._jit_vj)]
    print(json.dumps({"q": r.q_star.hex(), "loaded": sum(f.loaded for f in ks),
                      "compiled": sum(f.compiled for f in ks)}))
""")


def test_a_repeat_run_reads_every_liquid_kernel_and_gives_the_same_bits(tmp_path):
    first = _run(RIGID_SCRIPT, cache=tmp_path)
    second = _run(RIGID_SCRIPT, cache=tmp_path)
    assert first["compiled"] > 0 and first["loaded"] == 0
    assert second["compiled"] == 0 and second["loaded"] == first["compiled"]
    assert second["q"] == first["q"]


def test_an_unusable_cache_directory_is_named_once_and_the_run_goes_on(tmp_path):
    in_the_way = tmp_path / "a-file"
    in_the_way.write_text("not a directory")
    env = {**os.environ, "ROLLNIP_JAX_CACHE": str(in_the_way)}
    done = subprocess.run(
        [sys.executable, "-c", "import rollnip.fem._jax as j; print(j.CACHE_ENABLED)"],
        env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip() == "False"
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and str(in_the_way) in lines[0], done.stderr
    assert "ROLLNIP_JAX_CACHE" in lines[0]
