"""The crowd's force model, shared by the simulator (``groupnav.sim.crowd``, which drives
people by it) and the least-force planner (``groupnav.planning.spacetime``, which predicts
how hard the robot pushes them): the constants and the Moussaïd 2009 pair interaction."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SocialForceParams:
    """Model constants; defaults are design.md §8 (Moussaïd 2009/2010 fits)."""

    tau: float = 0.5  # s, goal relaxation time
    ped_factor: float = 5.1  # m/s², A of the 2009 interaction
    ped_lambda: float = 2.0
    ped_gamma: float = 0.35
    ped_n: float = 2.0
    ped_n_prime: float = 3.0
    wall_factor: float = 10.0  # m/s²
    wall_sigma: float = 0.2  # m
    coherence_factor: float = 3.0
    coherence_ramp: float = 0.2  # m over which coherence goes from 0 to full
    group_repulsion_factor: float = 1.0
    group_repulsion_distance: float = 0.55  # m, centre distance
    gaze_factor: float = 4.0
    fov_deg: float = 90.0  # half field of view for the gaze force
    contact_stiffness: float = 100.0  # 1/s², spring on the gap (stable at 0.1 s steps)
    contact_margin: float = 0.05  # m, the spring acts below this gap
    max_speed_factor: float = 1.3  # speed capped at this times the desired speed
    substeps: int = 1  # integration steps per world step
    projection_iterations: int = 8


def interaction_terms(
    ex: np.ndarray, ey: np.ndarray, dist: np.ndarray, dvx: np.ndarray, dvy: np.ndarray, p: SocialForceParams
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The Moussaïd 2009 interaction of walker i with a body j, elementwise over any shape:
    ``e = (ex, ey)`` the unit vector from i to j, ``dist`` their centre distance and
    ``dv = v_i - v_j``. Returns the unit direction ``t`` (tx, ty) and the slow-down and signed
    turn magnitudes (in units of ``ped_factor``): the force on i is
    ``ped_factor * (-slow * t + turn * n_t)``, ``n_t = (-ty, tx)``."""
    tx = p.ped_lambda * dvx + ex
    ty = p.ped_lambda * dvy + ey
    dlen = np.maximum(np.sqrt(tx * tx + ty * ty), 1e-6)
    tx /= dlen
    ty /= dlen
    theta = np.arctan2(ex * ty - ey * tx, ex * tx + ey * ty)
    b = p.ped_gamma * dlen
    base = -dist / b
    bt2 = (b * theta) ** 2
    slow = np.exp(base - p.ped_n_prime**2 * bt2)
    turn = np.exp(base - p.ped_n**2 * bt2)
    turn = np.where(theta > 0, turn, -turn)
    return tx, ty, slow, turn
