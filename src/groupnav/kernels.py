"""Compiled kernels of the one-scene fast paths (numba; optional: ``pip install groupnav[fast]``).

On the robot the group classifier and the predictor run on one small scene per plan,
where numpy and torch calls cost more in dispatch than in arithmetic. In
``predict/fast.py`` an LSTM cell is eight numpy or torch calls on a (4h, P) array
of a few thousand floats: each call costs a few microseconds of dispatch, more than
its arithmetic. Here a whole encoder or decoder is one compiled loop, and so is
pool_net's pair layer (products included); the other products stay with BLAS. The sigmoid uses
a vectorisable float32 exp (Cephes' ``expf``: range reduction by ln 2, a degree-6
polynomial, the power of two built in the exponent bits; within 2 ulp of the exact
exp on the clamped range), which is what lets the compiler run the loop in SIMD.

In ``planning/local/planner.py`` the time-aware blocking of a crowded cycle (which contacts
of walkers' predicted discs and group space, at every candidate rotation, lie in their
windows) is one pass per speed cap and scale.

In ``planning/spacetime.py`` a layer of the least-force search (every cell, move and
walker) is one loop, without the (cells, moves, walkers) temporaries.

In ``groups/fast.py`` the pair features of a fully observed scene (about 50 numpy
calls on (T, pairs) arrays) and the RBF SVM are one compiled loop over the pairs in the
classifier's gate.

``AVAILABLE`` is False when numba is not installed; the fast paths then keep their
numpy operations, which compute the same functions.
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # the numpy fast path remains
    numba = None

AVAILABLE = numba is not None


def _can_cache() -> bool:
    """numba refuses ``cache=True`` where it finds no writable cache folder (a read-only
    install without a writable home): compile at every start there instead of failing."""
    try:
        numba.njit(cache=True)(lambda: 0)
    except RuntimeError:
        return False
    return True


if AVAILABLE:
    f32 = np.float32
    _CACHE = _can_cache()
    _jit = numba.njit(fastmath=True, boundscheck=False, error_model="numpy", cache=_CACHE, nogil=True)

    @numba.njit(fastmath=True, inline="always")
    def _exp_parts(v):
        """exp(v) as (mantissa part, exponent bits): their product, once the bits are read
        as float32, is exp(v). Rounding n with a branch (not a magic constant, which
        fastmath would fold away) keeps |r| <= ln2 / 2."""
        v = min(max(v, f32(-87.0)), f32(88.0))
        y = v * f32(1.44269504)
        n = np.int32(y + f32(0.5)) if y >= 0 else np.int32(y - f32(0.5))
        fn = f32(n)
        r = v - fn * f32(0.693359375) + fn * f32(2.12194440e-4)
        p = f32(1.9875691500e-4)
        p = p * r + f32(1.3981999507e-3)
        p = p * r + f32(8.3334519073e-3)
        p = p * r + f32(4.1665795894e-2)
        p = p * r + f32(1.6666665459e-1)
        p = p * r + f32(5.0000001201e-1)
        return p * r * r + r + f32(1.0), (n + np.int32(127)) << np.int32(23)

    @_jit
    def _sigmoid(x, bits):
        """x ← σ(x) in place (1-D); ``bits`` int32 scratch of at least its size."""
        n = x.size
        for i in range(n):
            e, b = _exp_parts(-x[i])
            x[i] = e
            bits[i] = b
        scale = bits.view(np.float32)
        for i in range(n):
            x[i] = f32(1.0) / (f32(1.0) + x[i] * scale[i])

    @_jit
    def lstm_cell(gates, g0, c, c0, h, h0, d, first):
        """``fast._cell`` in one pass on C-contiguous float32 (rows, R) arrays: the gates are
        rows g0 … g0 + 4d of ``gates`` (pre-activations, torch's gate order, cell-gate block
        doubled; overwritten), the cell state rows c0 … c0 + d of c (updated in place;
        ``first``: a zero state, c's input ignored), the output goes to rows h0 … h0 + d of
        h. The loops run over flat slices (offset indices would stop the SIMD code)."""
        r = gates.shape[1]
        if (gates.shape[0] < g0 + 4 * d or c.shape[0] < c0 + d or h.shape[0] < h0 + d
                or c.shape[1] != r or h.shape[1] != r):
            raise ValueError("lstm_cell: the row ranges or column counts do not fit the arrays")
        n = d * r
        g = gates.reshape(-1)[g0 * r : (g0 + 4 * d) * r]
        cf = c.reshape(-1)[c0 * r : c0 * r + n]
        hf = h.reshape(-1)[h0 * r : h0 * r + n]
        g_in, g_forget, g_cell, g_out = g[:n], g[n : 2 * n], g[2 * n : 3 * n], g[3 * n :]
        bits = np.empty(4 * n, np.int32)
        _sigmoid(g, bits)
        for i in range(n):
            cell_in = g_in[i] * (f32(2.0) * g_cell[i] - f32(1.0))  # σ(i) · tanh(cell gate)
            ci = cell_in if first else g_forget[i] * cf[i] + cell_in
            cf[i] = ci
            g_in[i] = f32(2.0) * ci
        _sigmoid(g_in, bits)  # tanh c = 2σ(2c) − 1
        for i in range(n):
            hf[i] = g_out[i] * (f32(2.0) * g_in[i] - f32(1.0))

    @_jit
    def lstm_sequence(rel, w_x, b, k1, w_h, h, c):
        """n LSTMs of hidden size d side by side over displacements rel (T, 2, R) from step 1
        on: gates = w_x · rel[t] + w_h[k] · h + b, LSTM k in rows k·4d … of w_x (n·4d, 2),
        b and k1 (n·4d, 1); step 1's recurrent term and bias are k1 (its state h1 is the
        same for all). h and c (n·d, R): c holds the state after step 0 and both end as
        the state after the last step."""
        n, g4, d = w_h.shape
        r = rel.shape[2]
        for t in range(1, rel.shape[0]):
            for k in range(n):
                if t == 1:
                    gates = np.empty((g4, r), np.float32)
                    for row in range(g4):
                        gates[row] = k1[k * g4 + row, 0]
                else:
                    gates = np.dot(w_h[k], h[k * d : (k + 1) * d])
                for row in range(g4):
                    wx0, wx1 = w_x[k * g4 + row, 0], w_x[k * g4 + row, 1]
                    bias = b[k * g4 + row, 0] if t > 1 else f32(0.0)  # step 1's is in k1
                    line = gates[row]
                    for q in range(r):
                        line[q] += wx0 * rel[t, 0, q] + wx1 * rel[t, 1, q] + bias
                lstm_cell(gates, 0, c, k * d, h, k * d, d, False)

    @_jit
    def sgan_decode(first_w, first, step_w, hs):
        """Social GAN's decoder: hs (T, 1 + d, R) receives the states [1, h] (row 0 already 1);
        step 0's gates are first_w · first, step t's step_w · hs[t − 1]."""
        c = np.empty((hs.shape[1] - 1, hs.shape[2]), np.float32)
        d = c.shape[0]
        lstm_cell(np.dot(first_w, first), 0, c, 0, hs[0], 1, d, True)
        for t in range(1, hs.shape[0]):
            lstm_cell(np.dot(step_w, hs[t - 1]), 0, c, 0, hs[t], 1, d, False)

    @_jit
    def navigan_decode(intent_w, force_w, out_w, state, pos, goal, d, attention, out):
        """Navi-GAN's decoder (``FastGenerator._navigan``): state (5 + 2d + noise, R) rows
        [rel, goal − pos, 1, h_intent, h_force], pos and goal (2, R); out (T, 2, R) gets the
        displacements. ``attention``: mix the two branches by the sigmoid of out_w's last row."""
        r = state.shape[1]
        c_i = np.empty((d, r), np.float32)
        c_f = np.empty((state.shape[0] - 5 - d, r), np.float32)
        for t in range(out.shape[0]):
            lstm_cell(np.dot(intent_w, state[: 5 + d]), 0, c_i, 0, state, 5, d, t == 0)
            lstm_cell(np.dot(force_w, state[4:]), 0, c_f, 0, state, 5 + d, c_f.shape[0], t == 0)
            mixed = np.dot(out_w, state[4:])
            for q in range(r):
                w = f32(1.0) / (f32(1.0) + np.exp(-mixed[4, q])) if attention else f32(0.0)
                for a in range(2):
                    v = mixed[2 + a, q] + (mixed[a, q] - mixed[2 + a, q]) * w if attention else mixed[a, q]
                    state[a, q] = v
                    pos[a, q] += v
                    state[2 + a, q] = goal[a, q] - pos[a, q]
                    out[t, a, q] = v

    POOL_PAIRS = 4  # pairs (i, j) per block of pool_net's pair layer: 4 × 2 accumulators fit AVX2's registers

    @_jit
    def pool_net(per_j, pos, a, w_out_t, b_out, out):
        """out[i] ← max_j max(w_out · max(per_j[j] + a·(pos[j] − pos[i]), 0) + b_out, 0):
        pool_net's pair layer (per_j: each agent's hidden and bias terms, overwritten; a
        (2, hidden) the folded position embedding; w_out_t (out, hidden)), ReLUs and max over
        j. The P² × hidden × out products are the whole cost, so the loop is blocked for them:
        the activations of POOL_PAIRS pairs sit in a small scratch and each pass over them
        accumulates two outputs of all of them, which reads every weight once per block and
        keeps eight independent sums in flight (BLAS, at 8 output columns, is slower here and
        needs the activations of many pairs in memory)."""
        p, m = per_j.shape
        d = w_out_t.shape[0]
        if (pos.shape[0] != p or a.shape[1] != m or w_out_t.shape[1] != m or b_out.shape[0] != d
                or out.shape[0] != p or out.shape[1] != d):
            raise ValueError("pool_net: array shapes do not fit")
        proj = np.empty((p, m), np.float32)  # a · pos of every agent
        for i in range(p):
            for k in range(m):
                proj[i, k] = a[0, k] * pos[i, 0] + a[1, k] * pos[i, 1]
        for j in range(p):
            per_j[j] += proj[j]
        x = np.zeros((POOL_PAIRS, m), np.float32)  # rows past a short last block: stale, ignored
        x0, x1, x2, x3 = x[0], x[1], x[2], x[3]
        sums = np.empty((2, POOL_PAIRS), np.float32)
        for i in range(p):
            v = proj[i]
            best = out[i]
            best[:] = f32(0.0)  # the max of ReLU outputs
            for j0 in range(0, p, POOL_PAIRS):
                pairs = min(POOL_PAIRS, p - j0)
                for q in range(pairs):
                    u, line = per_j[j0 + q], x[q]
                    for k in range(m):
                        t = u[k] - v[k]
                        line[k] = t if t > f32(0.0) else f32(0.0)
                for e0 in range(0, d, 2):
                    e1 = min(e0 + 1, d - 1)  # odd d: the last output twice
                    w0, w1 = w_out_t[e0], w_out_t[e1]
                    s0 = s1 = s2 = s3 = t0 = t1 = t2 = t3 = f32(0.0)
                    for k in range(m):
                        c0, c1 = w0[k], w1[k]
                        s0 += x0[k] * c0
                        s1 += x1[k] * c0
                        s2 += x2[k] * c0
                        s3 += x3[k] * c0
                        t0 += x0[k] * c1
                        t1 += x1[k] * c1
                        t2 += x2[k] * c1
                        t3 += x3[k] * c1
                    sums[0, 0], sums[0, 1], sums[0, 2], sums[0, 3] = s0, s1, s2, s3
                    sums[1, 0], sums[1, 1], sums[1, 2], sums[1, 3] = t0, t1, t2, t3
                    for r, e in ((0, e0), (1, e1)):
                        for q in range(pairs):
                            y = sums[r, q] + b_out[e]
                            if y > best[e]:
                                best[e] = y

    @numba.njit(cache=_CACHE, nogil=True)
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

    @_jit
    def rbf_decision(features, mean, scale, sv_t, dual, gamma, out):
        """out[q] ← Σ_s dual[s] · exp(−γ‖z_q − sv_s‖²) with z the standardised features; sv_t
        (F, S) float32, feature-major, so the loop over support vectors runs in SIMD."""
        n_f, n_s = sv_t.shape
        if features.shape[1] != n_f or mean.shape[0] != n_f or scale.shape[0] != n_f or dual.shape[0] != n_s \
                or out.shape[0] != features.shape[0]:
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
                e, b = _exp_parts(-g * acc[s])
                acc[s] = e
                bits[s] = b
            scale_bits = bits.view(np.float32)
            total = f32(0.0)
            for s in range(n_s):
                total += dual[s] * acc[s] * scale_bits[s]
            out[q] = total


    @_jit
    def timed_block_counts(key, arc, point, lo, hi, include, counts):
        """counts[key[q]] += 1 for every timed contact q (``LocalPlanner._contacts``) of an
        included point whose first-contact arc lies in that point's window [lo, hi]: the
        local planner's ``_timed_hits`` and the bincount of ``_TimedScene.blocked`` in one
        pass, without the temporaries (a crowded cycle reads every contact again at each
        speed cap and scale)."""
        for q in range(key.shape[0]):
            p = point[q]
            if include[p]:
                a = arc[q]
                if a >= lo[p] and a <= hi[p]:
                    counts[key[q]] += 1


    @_jit
    def spacetime_layer(cost, src, side, moves, cells, velocity, free, half_layer, people_xy, people_v, radius,
                        robot_r, margin, crowding, lam, gamma, n_prime, n, factor, step_cost, layer, out, parent):
        """One layer of ``planning.spacetime``'s search in one pass: from every source cell
        src[q] (flat index into the side × side grid) along every move, the robot at the
        move's middle (``half_layer`` s along ``velocity``) pushes each walker (at
        people_xy now, the layer's middle) with the Moussaïd force of
        ``sim.crowd.interaction_terms``; out[d] and parent[d] keep the cheapest arrival at
        each free cell d (out must hold inf on entry; ties go to the first source and move,
        as in the numpy path)."""
        for q in range(src.shape[0]):
            s = src[q]
            a = s // side
            b = s - a * side
            base = cost[s]
            cx, cy = cells[s, 0], cells[s, 1]
            for m in range(moves.shape[0]):
                a2 = a + moves[m, 0]
                b2 = b + moves[m, 1]
                if a2 < 0 or a2 >= side or b2 < 0 or b2 >= side:
                    continue
                d = a2 * side + b2
                if not free[d]:
                    continue
                vx, vy = velocity[m, 0], velocity[m, 1]
                x = cx + half_layer * vx
                y = cy + half_layer * vy
                force = 0.0
                close = False
                for p in range(people_xy.shape[0]):
                    dx = x - people_xy[p, 0]
                    dy = y - people_xy[p, 1]
                    dist = np.sqrt(dx * dx + dy * dy)
                    inv = 1.0 / max(dist, 1e-9)
                    ex, ey = dx * inv, dy * inv
                    tx = lam * (people_v[p, 0] - vx) + ex
                    ty = lam * (people_v[p, 1] - vy) + ey
                    dlen = max(np.sqrt(tx * tx + ty * ty), 1e-6)
                    tx /= dlen
                    ty /= dlen
                    theta = np.arctan2(ex * ty - ey * tx, ex * tx + ey * ty)
                    bb = gamma * dlen
                    bt2 = (bb * theta) ** 2
                    slow = np.exp(-dist / bb - n_prime * n_prime * bt2)
                    turn = np.exp(-dist / bb - n * n * bt2)
                    force += np.sqrt(slow * slow + turn * turn)
                    if dist - radius[p] - robot_r < margin:
                        close = True
                total = base + (factor * force + (crowding if close else 0.0) + step_cost) * layer
                if total < out[d]:
                    out[d] = total
                    parent[d] = s


def warm_up() -> None:
    """Compile (and cache on disk) every kernel by running the one-scene fast paths once on
    a small random scene: numba compiles at first call, 10–20 s on a 2-core machine."""
    import torch

    from groupnav.groups.fast import scene_same_group
    from groupnav.predict.neural import GeneratorPredictor, build_networks, model_config

    rng = np.random.default_rng(0)
    obs = np.cumsum(rng.normal(0, 0.3, size=(1, 4, 8, 2)), axis=2)
    mask, goals = np.ones((1, 4), bool), obs[:, :, -1] + 1
    scene_same_group(obs[0])
    one = np.zeros(1, np.int64)
    timed_block_counts(one, np.zeros(1, np.uint8), one, np.zeros(1), np.ones(1), np.ones(1, bool), one.copy())
    from groupnav.perception.types import PriorMap
    from groupnav.planning.spacetime import SpaceTimeConfig, SpaceTimePlanner

    SpaceTimePlanner(PriorMap(np.zeros((0, 2, 2))), 0.3, SpaceTimeConfig(horizon=0.5)).search(
        np.zeros(2), np.ones(2), rng.normal(size=(2, 2)), rng.normal(size=(2, 2)))
    for model in ("sgan-p", "group-navigan", "navigan"):
        torch.manual_seed(0)
        predictor = GeneratorPredictor(model, build_networks(model_config(model))[0], fast=True)
        predictor.predict(obs, mask, 8, 1, goals=goals, rng=rng)


if __name__ == "__main__":
    if AVAILABLE:
        warm_up()
