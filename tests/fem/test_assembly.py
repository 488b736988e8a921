"""Scatter-map assembly and JAX element kernels."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from rollnip.fem import ElementKernel, assemble_vector, build_scatter

RNG = np.random.default_rng(7)


def test_scatter_map_equals_coo_assembly_with_dropped_dofs_and_extras():
    ne, nd, n = 40, 5, 30
    dofs = RNG.integers(0, n, (ne, nd))
    rows = np.where(RNG.random((ne, nd)) < 0.2, -1, dofs)
    k = RNG.standard_normal((ne, nd, nd))
    extra = np.arange(0, n, 3)
    sm = build_scatter(rows, dofs, (n, n), extra, extra)
    a = sm.assemble(k, np.full(extra.size, 2.0)).toarray()
    r = np.repeat(rows[:, :, None], nd, axis=2).ravel()
    c = np.repeat(dofs[:, None, :], nd, axis=1).ravel()
    keep = r >= 0
    ref = sp.coo_matrix((k.ravel()[keep], (r[keep], c[keep])), shape=(n, n)).toarray()
    ref[extra, extra] += 2.0
    assert np.allclose(a, ref, atol=1e-13)
    # blocks scattered one by one give the same matrix
    b = sm.assemble([k[:13], k[13:]], np.full(extra.size, 2.0)).toarray()
    assert np.allclose(b, ref, atol=1e-13)
    vec = RNG.standard_normal((ne, nd))
    ref_v = np.zeros(n)
    np.add.at(ref_v, rows[rows >= 0], vec[rows >= 0])
    assert np.allclose(assemble_vector(vec, rows, n), ref_v)


def _cubic(u, data, p):
    x = data["x"]
    return jnp.array([u[0] ** 3 * x[0] + u[1], jnp.sin(u[0] * u[1]) + p * x[1] * u[1] ** 2])


def test_element_kernel_jacobians_match_finite_differences():
    kern = ElementKernel(_cubic)
    dofs = np.array([[0, 1], [1, 2], [2, 0]])
    x = RNG.standard_normal((3, 2))
    u = RNG.standard_normal(3)
    r, k = kern.residual_and_jacobian(u, dofs, {"x": x}, 0.7)
    assert np.allclose(r, kern.residual(u, dofs, {"x": x}, 0.7))
    eps = 1e-6
    for e in range(3):
        for j in range(2):
            du = np.zeros(3)
            du[dofs[e, j]] = eps
            fd = (kern.residual(u + du, dofs, {"x": x}, 0.7)[e]
                  - kern.residual(u - du, dofs, {"x": x}, 0.7)[e]) / (2 * eps)
            assert np.allclose(k[e, :, j], fd, atol=1e-7)
    dx = kern.data_jacobian("x", u, dofs, {"x": x}, 0.7)
    assert dx.shape == (3, 2, 2)
    xp = x.copy()
    xp[:, 1] += eps
    xm = x.copy()
    xm[:, 1] -= eps
    fd = (kern.residual(u, dofs, {"x": xp}, 0.7)
          - kern.residual(u, dofs, {"x": xm}, 0.7)) / (2 * eps)
    assert np.allclose(dx[:, :, 1], fd, atol=1e-7)


def test_a_batch_on_two_threads_gives_the_arrays_of_one_thread(monkeypatch):
    """The element batch split in two halves, the second on the helper thread, against the
    whole batch on one: every array equal to round-off (the halves are other compiled
    shapes, whose vectorised sin may differ in the last bit), at odd sizes too."""
    from rollnip.fem import _assembly
    from rollnip.numerics import threads

    kernel = ElementKernel(_cubic)
    for ne in (17, 301, 1000):
        u = RNG.standard_normal(ne + 1)
        dofs = np.stack([np.arange(ne), np.arange(1, ne + 1)], axis=1)
        data = {"x": RNG.standard_normal((ne, 2))}
        tangents = RNG.standard_normal((ne, 3, 2))
        with threads.limited(1):
            one = (kernel.residual(u, dofs, data, 0.5),
                   *kernel.residual_and_jacobian(u, dofs, data, 0.5),
                   kernel.data_directional("x", tangents, u, dofs, data, 0.5))
        monkeypatch.setattr(_assembly, "SPLIT_MIN", 16)
        monkeypatch.setattr(threads, "SOLVE_THREADS", 2)
        two = (kernel.residual(u, dofs, data, 0.5),
               *kernel.residual_and_jacobian(u, dofs, data, 0.5),
               kernel.data_directional("x", tangents, u, dofs, data, 0.5))
        for a, b in zip(one, two, strict=True):
            assert a.shape == b.shape and a.shape[0] == ne
            np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-15)


def test_on_two_threads_inside_itself_runs_in_turn(monkeypatch):
    """The coupled nip's liquid and cover parts run on the two threads, and each may split
    its own kernel with ``on_two_threads`` (fine meshes): inside, the halves run in turn
    on that thread; the one helper thread never waits for itself (a deadlock)."""
    import threading

    from rollnip.numerics import threads

    monkeypatch.setattr(threads, "SOLVE_THREADS", 2)

    def part(tag: str):
        def halves():
            return threads.on_two_threads(lambda: (tag, threading.current_thread().name),
                                          lambda: (tag, threading.current_thread().name))
        return halves

    out: dict[str, object] = {}
    runner = threading.Thread(
        target=lambda: out.setdefault("both", threads.on_two_threads(part("a"), part("b"))),
        daemon=True)
    runner.start()
    runner.join(timeout=60)
    assert not runner.is_alive(), "on_two_threads waited for its own helper thread"
    (a1, a2), (b1, b2) = out["both"]
    assert a1 == a2 == ("a", runner.name)
    assert b1 == b2 and b1[1] != runner.name and b1[1].startswith("rollnip-solve")
    # a batch inside one of the two parts is not split into halves run in turn
    inside = threads.on_two_threads(threads.available, threads.available)
    assert threads.available() == 2 and inside == (1, 1)
    with threads.limited(1):
        assert threads.on_two_threads(part("c"), part("d")) == (
            (("c", threading.current_thread().name),) * 2,
            (("d", threading.current_thread().name),) * 2)
