"""Compiled kernels of the one-scene group classifier (``groups/fast.py``; numba, optional):
the pair features of a fully observed scene (about 50 numpy calls on (T, pairs) arrays)
and the RBF SVM, each one loop over the pairs in the classifier's gate.
"""

from __future__ import annotations

import numpy as np

from groupnav.core.jit import AVAILABLE

if AVAILABLE:
    from groupnav.core.jit import exact_jit, exp_parts, f32, jit

    @exact_jit
    def pair_features(positions, vel, rows, cols, dt, s0, out):
        """``features.time_major_features`` of pairs (rows[q], cols[q]) of agents observed at
        every sample: positions and velocities (``agent_velocities``) (P, T, 2) float64; into
        out (Q, 12). Same formulas, same order of operations per sample (float64, no fastmath)."""
        n_t = positions.shape[1]
        if out.shape[0] != len(rows) or len(cols) != len(rows) or out.shape[1] != 12 or vel.shape != positions.shape:
            raise ValueError("pair_features: array shapes do not fit")
        s0sq = s0 * s0
        w = 1.0 / n_t
        dist = np.empty(n_t)
        for q in range(len(rows)):
            i, j = rows[q], cols[q]
            sums = np.zeros(9)
            for t in range(n_t):
                dx = positions[j, t, 0] - positions[i, t, 0]
                dy = positions[j, t, 1] - positions[i, t, 1]
                ax, ay = vel[i, t, 0], vel[i, t, 1]
                bx, by = vel[j, t, 0], vel[j, t, 1]
                d = np.sqrt(dx * dx + dy * dy)
                si2, sj2 = ax * ax + ay * ay, bx * bx + by * by
                si, sj = np.sqrt(si2), np.sqrt(sj2)
                dspeed = abs(si - sj)
                smin_sq = min(si2, sj2)
                dot = ax * bx + ay * by
                heading = smin_sq / (smin_sq + s0sq) * (1.0 - dot / max(si * sj, 1e-12))
                ex, ey = ax - bx, ay - by
                dvel = np.sqrt(ex * ex + ey * ey)
                wx, wy = ax + bx, ay + by
                walk_sq = wx * wx + wy * wy
                side = walk_sq / (walk_sq + 4 * s0sq) * (abs(dx * wy - dy * wx) / max(d * np.sqrt(walk_sq), 1e-9))
                tt = t * dt
                dist[t] = d
                for k, v in enumerate((d, dspeed, dvel, heading, side, dot, si2, sj2, tt)):
                    sums[k] += v * w
                if t == n_t - 1:
                    out[q, 0], out[q, 1], out[q, 2] = d, dspeed, heading
            mean_d, mean_t = sums[0], sums[8]
            var_d = var_t = cov = 0.0
            for t in range(n_t):
                dc, tc = dist[t] - mean_d, t * dt - mean_t
                var_d += dc * dc * w
                var_t += tc * tc * w
                cov += dc * tc * w
            out[q, 3] = mean_d
            out[q, 4] = cov / var_t if var_t > 0 else 0.0
            out[q, 5], out[q, 6], out[q, 7] = sums[1], sums[2], sums[3]
            out[q, 8] = sums[5] / np.sqrt(sums[6] * sums[7] + s0sq * s0sq)
            out[q, 9] = sums[4]
            out[q, 10] = np.sqrt(var_d)
            out[q, 11] = 1.0

    @jit
    def rbf_decision(features, mean, scale, sv_t, dual, gamma, out):
        """out[q] ← Σ_s dual[s] · exp(−γ‖z_q − sv_s‖²) with z the standardised features; sv_t
        (F, S) float32, feature-major, so the loop over support vectors runs in SIMD."""
        n_f, n_s = sv_t.shape
        if (
            features.shape[1] != n_f
            or mean.shape[0] != n_f
            or scale.shape[0] != n_f
            or dual.shape[0] != n_s
            or out.shape[0] != features.shape[0]
        ):
            raise ValueError("rbf_decision: array shapes do not fit")
        z = np.empty(n_f, np.float32)
        acc = np.empty(n_s, np.float32)
        bits = np.empty(n_s, np.int32)
        g = f32(gamma)
        for q in range(features.shape[0]):
            for k in range(n_f):
                z[k] = f32((features[q, k] - mean[k]) / scale[k])
            for s in range(n_s):
                acc[s] = f32(0.0)
            for k in range(n_f):
                zk = z[k]
                for s in range(n_s):
                    diff = zk - sv_t[k, s]
                    acc[s] += diff * diff
            for s in range(n_s):
                e, b = exp_parts(-g * acc[s])
                acc[s] = e
                bits[s] = b
            scale_bits = bits.view(np.float32)
            total = f32(0.0)
            for s in range(n_s):
                total += dual[s] * acc[s] * scale_bits[s]
            out[q] = total
