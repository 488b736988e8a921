"""The scalar results every model reports: one definition of the CLI's JSON contract."""

from __future__ import annotations

from typing import Any


def core_summary(res: Any, model: str, cover: str, h0: float) -> dict[str, Any]:
    """The keys ``rollnip solve --json`` promises for every model.

    ``res`` has ``q_star``, ``load``, ``p_max``, ``x_p_max``, ``h_min``, ``x_h_min``,
    ``converged`` and ``newton`` (a :class:`rollnip.NewtonResult`); models add their
    own extras after these.
    """
    return {
        "model": model,
        "cover": cover,
        "q_star": res.q_star,
        "load": res.load,
        "p_max": res.p_max,
        "x_p_max": res.x_p_max,
        "h_min": res.h_min,
        "film_min": res.h_min,
        "x_h_min": res.x_h_min,
        "h0": h0,
        "converged": res.converged,
        "newton_iterations": res.newton.iterations,
        "residual_norm": res.newton.residual_norm,
    }
