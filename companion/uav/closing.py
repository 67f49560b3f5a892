"""A guided UAV's velocity setpoint limited so that no neighbour is closed on faster than both
can brake before the avoidance radius (beyond the paper; docs/equations.md, "Guided UAV betas:
a closing speed both can brake from").

The paper's avoidance (eqs 13-16) is a force that grows as two UAVs come within ``dR_avoid``; it
has no notion of speed, so two UAVs that meet at 4 m/s each, converging on the ring from far
away, pass inside it before the force has turned them (convoy seed 109: 2.4 m, 0.80 dR_avoid).
This limit is on velocities instead: for each neighbour ``j`` at distance ``d`` along the unit
vector ``u`` (from this UAV to it), the closing speed ``(v - v_j) . u`` may be at most
``sqrt(2 a (d - d_min))``, the speed from which the pair stops at ``d_min`` braking at ``a``
between them. A setpoint that closes faster has its component along ``u`` reduced by half the
excess: the neighbour, running the same rule, takes the other half (a reciprocal rule, as in
reciprocal velocity obstacles). Pure numpy, no state.
"""

from __future__ import annotations

import numpy as np

__all__ = ["limit_closing"]


def limit_closing(velocity: np.ndarray, position: np.ndarray, peer_positions: np.ndarray,
                  peer_velocities: np.ndarray, d_min: float, decel: float) -> np.ndarray:
    """``velocity`` (2,) m/s of a UAV at ``position`` (2,) m, limited against the neighbours at
    ``peer_positions`` (N, 2) moving at ``peer_velocities`` (N, 2) (module docstring): each
    pair's closing speed at most ``sqrt(2 decel max(0, d - d_min))``, half of any excess taken
    off this UAV's velocity along the line to that neighbour, the neighbours in turn. ENU (or
    any one horizontal frame), metres, m/s, m/s^2 (``decel`` > 0)."""
    v = np.array(velocity, dtype=float).reshape(2)
    peers = np.asarray(peer_positions, dtype=float).reshape(-1, 2)
    vels = np.asarray(peer_velocities, dtype=float).reshape(-1, 2)
    if not decel > 0:
        raise ValueError(f"limit_closing: decel must be > 0, got {decel}")
    rel = peers - np.asarray(position, dtype=float).reshape(2)
    d = np.hypot(rel[:, 0], rel[:, 1])
    ok = d > 1e-9
    u = np.zeros_like(rel)
    u[ok] = rel[ok] / d[ok, None]
    allowed = np.sqrt(2.0 * decel * np.maximum(0.0, d - d_min))
    for k in np.flatnonzero(ok):
        excess = float((v - vels[k]) @ u[k]) - float(allowed[k])
        if excess > 0.0:
            v -= 0.5 * excess * u[k]
    return v
