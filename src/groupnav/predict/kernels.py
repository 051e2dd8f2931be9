"""Compiled kernels of the one-scene predictor (``predict/fast.py``; numba, optional).

On the robot the predictor runs on one small scene per plan, where numpy and torch calls
cost more in dispatch than in arithmetic: an LSTM cell is eight numpy or torch calls on a
(4h, P) array of a few thousand floats. Here a whole encoder or decoder is one compiled
loop, and so is pool_net's pair layer (products included); the other products stay with
BLAS. The sigmoid uses the vectorisable float32 exp of :mod:`groupnav.core.jit`.
"""

from __future__ import annotations

import numpy as np

from groupnav.core.jit import AVAILABLE

if AVAILABLE:
    from groupnav.core.jit import exp_parts, f32, jit

    @jit
    def _sigmoid(x, bits):
        """x ← σ(x) in place (1-D); ``bits`` int32 scratch of at least its size."""
        n = x.size
        for i in range(n):
            e, b = exp_parts(-x[i])
            x[i] = e
            bits[i] = b
        scale = bits.view(np.float32)
        for i in range(n):
            x[i] = f32(1.0) / (f32(1.0) + x[i] * scale[i])

    @jit
    def lstm_cell(gates, g0, c, c0, h, h0, d, first):
        """``fast._cell`` in one pass on C-contiguous float32 (rows, R) arrays: the gates are
        rows g0 … g0 + 4d of ``gates`` (pre-activations, torch's gate order, cell-gate block
        doubled; overwritten), the cell state rows c0 … c0 + d of c (updated in place;
        ``first``: a zero state, c's input ignored), the output goes to rows h0 … h0 + d of
        h. The loops run over flat slices (offset indices would stop the SIMD code)."""
        r = gates.shape[1]
        if (
            gates.shape[0] < g0 + 4 * d
            or c.shape[0] < c0 + d
            or h.shape[0] < h0 + d
            or c.shape[1] != r
            or h.shape[1] != r
        ):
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

    @jit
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

    @jit
    def sgan_decode(first_w, first, step_w, hs):
        """Social GAN's decoder: hs (T, 1 + d, R) receives the states [1, h] (row 0 already 1);
        step 0's gates are first_w · first, step t's step_w · hs[t − 1]."""
        c = np.empty((hs.shape[1] - 1, hs.shape[2]), np.float32)
        d = c.shape[0]
        lstm_cell(np.dot(first_w, first), 0, c, 0, hs[0], 1, d, True)
        for t in range(1, hs.shape[0]):
            lstm_cell(np.dot(step_w, hs[t - 1]), 0, c, 0, hs[t], 1, d, False)

    @jit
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

    @jit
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
        if (
            pos.shape[0] != p
            or a.shape[1] != m
            or w_out_t.shape[1] != m
            or b_out.shape[0] != d
            or out.shape[0] != p
            or out.shape[1] != d
        ):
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
