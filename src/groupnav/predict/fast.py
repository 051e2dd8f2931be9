"""Inference-only fast path for one scene: a trained generator re-run in numpy.

On the robot a predictor sees one scene at a time (1 robot + N pedestrians, a few
samples). There the torch generators spend their time in per-operation overhead,
not arithmetic: about 100 small operations of several microseconds each, and a
pair layer whose ReLU and product torch runs slowly at this shape. ``FastGenerator``
copies a generator's weights into float32 arrays once and computes the same function
with fewer and cheaper operations:

- linear maps that feed linear maps are folded: input embeddings into LSTM input
  weights, the SGAN decoder's output layer into its next input, Navi-GAN's
  intention output into the force cell's input, the goal embedding into the
  intention MLP; biases ride in the products as a column of ones in the state;
- an encoder's first step sees a zero displacement and a zero state, the same for
  every agent, so it is computed once; Navi-GAN's two encoders, which read the same
  displacements, run as one LSTM with block-diagonal weights;
- an LSTM cell is eight array operations: one sigmoid gives all four gates
  (tanh x = 2σ(2x) − 1 on doubled cell-gate weights);
- transcendental functions and the wide ReLU use torch's vectorised kernels when
  torch runs on one thread, numpy's otherwise (``groupnav.threads``);
- pool_net is the dense (i, j, hidden) form of ``PoolNet._pool_one_scene``, in a work
  array kept between calls;
- all K samples are rows of one array; everything runs on the calling thread.

Outputs equal the torch generator's to float32 rounding, with the same noise
(``tests/predict/test_fast.py``). Models that pool at every decoder step are not
covered: ``FastGenerator.supports`` says so and the caller keeps the torch path.
"""

from __future__ import annotations

import threading
from typing import TypeGuard, cast

import numpy as np
import torch
from scipy.special import expit
from torch import nn

from groupnav.core import jit
from groupnav.predict import kernels
from groupnav.predict.navigan import MIN_HEADING_STEP, NaviGANConfig, NaviGANGenerator
from groupnav.predict.sgan import PoolNet, SGANGenerator, TrajectoryEncoder
from groupnav.threads import one_blas_thread, relu_, sigmoid_, tanh


def _np(t: torch.Tensor) -> np.ndarray:
    """A parameter as float64: folding is done in double, then rounded once."""
    return t.detach().cpu().double().numpy()


def _f32(*arrays: np.ndarray) -> list[np.ndarray]:
    return [np.ascontiguousarray(a, dtype=np.float32) for a in arrays]


def _with_bias(weight: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """(1 + d, m) weights for inputs whose first column is 1."""
    return np.vstack([bias[None], weight])


def _doubled(w: np.ndarray) -> np.ndarray:
    """Gate pre-activation weights (4h, …), feature-major, with the cell-gate block × 2 (exact)."""
    hd = w.shape[0] // 4
    w = w.copy()
    w[2 * hd : 3 * hd] *= 2
    return w


def _cell(gates: np.ndarray, c: np.ndarray | None, out: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """LSTM update from pre-activations (4h, R), feature-major, in torch's gate order (input,
    forget, cell, output) with the cell block doubled (``_doubled``): each gate a contiguous
    block, so every operation is one contiguous loop. ``gates`` is overwritten and ``c``
    (h, R) updated in place (None: a zero state); ``h`` goes to ``out`` when given.
    Returns (h, c). One compiled call where numba is installed (``kernels.py``)."""
    hd = gates.shape[0] // 4
    if jit.AVAILABLE:
        first = c is None
        if c is None:
            c = np.empty((hd, gates.shape[1]), np.float32)
        if out is None:
            out = np.empty_like(c)
        kernels.lstm_cell(gates, 0, c, 0, out, 0, hd, first)
        return out, c
    sigmoid_(gates)
    ig = gates[2 * hd : 3 * hd]
    ig *= 2
    ig -= 1  # tanh of the cell gate
    ig *= gates[:hd]
    if c is None:
        c = ig
    else:
        c *= gates[hd : 2 * hd]
        c += ig
    h = tanh(c, out=out)
    h *= gates[3 * hd :]
    return h, c


class _LSTM:
    """``gates = x @ w_x + h @ w_h + b`` (float64) of a torch LSTM or LSTMCell whose input
    is an affine map of ``x``: ``input_weight`` (e, d) and ``input_bias`` (e,), folded in."""

    def __init__(
        self, w_ih: torch.Tensor, w_hh: torch.Tensor, bias: np.ndarray, input_weight: np.ndarray, input_bias: np.ndarray
    ) -> None:
        w_ih64 = _np(w_ih)
        self.w_x = (w_ih64 @ input_weight).T  # (d, 4h)
        self.b = w_ih64 @ input_bias + bias
        self.w_h = _np(w_hh).T  # (h, 4h)

    @classmethod
    def of_cell(cls, cell: nn.LSTMCell, embed: nn.Linear) -> _LSTM:
        return cls(
            cell.weight_ih, cell.weight_hh, _np(cell.bias_ih) + _np(cell.bias_hh), _np(embed.weight), _np(embed.bias)
        )

    @classmethod
    def of_encoder(cls, enc: TrajectoryEncoder) -> _LSTM:
        lstm = enc.lstm
        # nn.LSTM registers its per-layer parameters by name: typed Tensor | Module
        w_ih, w_hh = cast(torch.Tensor, lstm.weight_ih_l0), cast(torch.Tensor, lstm.weight_hh_l0)
        b_ih, b_hh = cast(torch.Tensor, lstm.bias_ih_l0), cast(torch.Tensor, lstm.bias_hh_l0)
        return cls(w_ih, w_hh, _np(b_ih) + _np(b_hh), _np(enc.embed.weight), _np(enc.embed.bias))


class _Encoder:
    """``TrajectoryEncoder``s (embedding + LSTM) reading the same displacements, run side by
    side (LSTM k's gates in rows k·4h …, its state in rows k·h …); the first step is
    precomputed (its input rel[0] = 0 and its state are the same for all agents)."""

    def __init__(self, *encoders: TrajectoryEncoder) -> None:
        lstms = [_LSTM.of_encoder(e) for e in encoders]
        self.hd = lstms[0].w_h.shape[0]
        self.w_x, self.b = _f32(
            np.vstack([_doubled(m.w_x.T) for m in lstms]), np.vstack([_doubled(m.b[:, None]) for m in lstms])
        )
        self.w_h = _f32(np.stack([_doubled(m.w_h.T) for m in lstms]))[0]  # (n, 4h, h)
        biases = np.split(self.b, len(lstms))
        first = [_cell(b.copy(), None) for b in biases]
        self.h1, self.c1 = np.vstack([h for h, _ in first]), np.vstack([c for _, c in first])
        self.k1 = np.vstack([w @ h + b for w, (h, _), b in zip(self.w_h, first, biases)])

    def __call__(self, rel_t: np.ndarray) -> np.ndarray:
        """Last hidden states (P, n·h), encoder k in columns k·h:(k+1)·h, from feature-major
        displacements (T, 2, P)."""
        n_t, p = rel_t.shape[0], rel_t.shape[2]
        if n_t == 1:
            return np.repeat(self.h1, p, axis=1).T
        c = np.repeat(self.c1, p, axis=1)
        h = np.empty_like(c)
        if jit.AVAILABLE:
            kernels.lstm_sequence(rel_t, self.w_x, self.b, self.k1, self.w_h, h, c)
            return h.T
        x = self.w_x @ rel_t[1:]  # input terms of steps 1 … T−1, (T − 1, n·4h, P)
        x[0] += self.k1
        x[1:] += self.b
        hd, g4 = self.hd, 4 * self.hd
        for t in range(n_t - 1):
            for k, w_h in enumerate(self.w_h):
                gates = x[t, k * g4 : (k + 1) * g4]
                if t > 0:
                    gates += np.dot(w_h, h[k * hd : (k + 1) * hd])
                _cell(gates, c[k * hd : (k + 1) * hd], out=h[k * hd : (k + 1) * hd])
        return h.T


class _MLP:
    """``sgan.mlp``: Linear layers, each followed by a ReLU where the Sequential has one;
    ``first`` (weight (in, out), bias) replaces the first layer (folded inputs)."""

    def __init__(self, seq: nn.Sequential, first: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        mods = list(seq)
        linears = {k: m for k, m in enumerate(mods) if isinstance(m, nn.Linear)}
        self.relu = [k + 1 < len(mods) and isinstance(mods[k + 1], nn.ReLU) for k in linears]
        self.layers = [tuple(_f32(_np(m.weight).T, _np(m.bias))) for m in linears.values()]
        if first is not None:
            self.layers[0] = tuple(_f32(*first))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        for (w, b), relu in zip(self.layers, self.relu):
            x = np.dot(x, w)
            x += b
            if relu:
                np.maximum(x, 0, out=x)
        return x


class _Pool:
    """``PoolNet`` on all P² pairs of one scene, factorised as in sgan.py:
    pre-activation of (i, j) = ``per_j[j] − pos_proj[i]``."""

    def __init__(self, pool: PoolNet) -> None:
        e = pool.embedding_dim
        w = _np(pool.hidden.weight)
        w_pos, w_h = w[:, :e], w[:, e:]
        self.a, self.w_h, self.b = _f32(
            (w_pos @ _np(pool.embed.weight)).T, w_h.T, w_pos @ _np(pool.embed.bias) + _np(pool.hidden.bias)
        )
        self.w_out, self.b_out = _f32(_np(pool.out.weight).T, _np(pool.out.bias))
        self.w_out_t = np.ascontiguousarray(self.w_out.T)  # (out, hidden) for the compiled kernel
        self._local = threading.local()

    def _buffer(self, rows: int, p: int) -> np.ndarray:
        """A (rows · P, hidden) work array kept between calls (per thread): allocating 2 MB
        afresh costs more in page faults (0.6 ms at 31 agents) than the layer's arithmetic."""
        buf = getattr(self._local, "buf", None)
        if buf is None or buf.shape[0] != rows * p:
            buf = self._local.buf = np.empty((rows * p, len(self.b)), np.float32)
        return buf

    def __call__(self, h: np.ndarray, pos: np.ndarray, weight: np.ndarray | None = None) -> np.ndarray:
        """(P, out) pooled features; ``weight`` (P, P) scales pair (i, j) before the max."""
        p = len(h)
        per_j = np.dot(h, self.w_h)
        per_j += self.b
        if jit.AVAILABLE and weight is None:
            out = np.empty((p, len(self.b_out)), np.float32)
            kernels.pool_net(per_j, np.ascontiguousarray(pos), self.a, self.w_out_t, self.b_out, out)
            return out
        pos_proj = np.dot(pos, self.a)
        per_j += pos_proj
        if weight is not None and np.count_nonzero(weight > 0) <= p * p // 4:
            return self._weighted(per_j, pos_proj, weight)
        pairs = self._buffer(p, p).reshape(p * p, -1)
        np.subtract(per_j[None, :, :], pos_proj[:, None, :], out=pairs.reshape(p, p, -1))
        feats = np.dot(relu_(pairs), self.w_out)
        feats += self.b_out
        np.maximum(feats, 0, out=feats)
        feats = feats.reshape(p, p, -1)
        if weight is not None:
            feats *= weight[:, :, None]
        return feats.max(axis=1)

    def _weighted(self, per_j: np.ndarray, pos_proj: np.ndarray, weight: np.ndarray) -> np.ndarray:
        """The weighted pool over the pairs of positive weight only (when they are at most a
        quarter of all: otherwise the dense form is faster). Exact: the self-pair
        weighs 1 (``group_weights``) and its feature is a ReLU output, so every row's max is
        at least 0, which a pair of weight <= 0 cannot exceed. Group pooling weighs only
        same-group pairs, so a scene of small groups needs a few dozen pairs, not P²."""
        keep = weight > 0
        np.fill_diagonal(keep, True)  # every row has its pair, in order: the segments below
        rows, cols = np.nonzero(keep)
        pre = per_j[cols]
        pre -= pos_proj[rows]
        feats = np.dot(relu_(pre), self.w_out)
        feats += self.b_out
        np.maximum(feats, 0, out=feats)
        feats *= weight[rows, cols][:, None]
        return np.maximum.reduceat(feats, np.searchsorted(rows, np.arange(len(weight))), axis=0)


def group_weights(obs: np.ndarray, same_group: np.ndarray) -> np.ndarray:
    """``navigan.group_pool_weights`` of one scene as a (P, P) matrix: I_ij · cos(θ_i − θ_j),
    self-pairs 1, the cosine replaced by 1 when either agent is slower than 0.1 m/s."""
    vel = obs[:, -1] - obs[:, -2] if obs.shape[1] > 1 else np.zeros_like(obs[:, 0])  # one sample: no heading
    speed = np.sqrt((vel * vel).sum(1))
    cos = np.dot(vel, vel.T) / np.maximum(speed[:, None] * speed[None, :], np.float32(1e-12))
    moving = speed >= MIN_HEADING_STEP
    cos[~(moving[:, None] & moving[None, :])] = 1
    member = same_group | np.eye(len(obs), dtype=bool)
    return member * cos


def scene_noise(k: int, p: int, dim: int, kind: str, generator: torch.Generator | None) -> np.ndarray:
    """(k·P, dim) noise drawn as ``sgan.draw_noise`` draws it for one scene of P agents
    (the same torch calls, so the same numbers for the same generator state)."""
    if kind == "global":
        z = torch.randn(k, 1, dim, generator=generator)
        return np.repeat(z.numpy(), p, axis=1).reshape(k * p, dim)
    return torch.randn(k * p, dim, generator=generator).numpy()


class FastGenerator:
    """A trained ``SGANGenerator`` or ``NaviGANGenerator`` for one scene at a time, in numpy.

    The weights are copied when it is built: build it again after changing them.
    """

    def __init__(self, generator: nn.Module) -> None:
        if not self.supports(generator):
            raise ValueError("the fast path covers Social GAN without per-step pooling and Navi-GAN models")
        c = self.config = generator.config
        self.navigan = isinstance(generator, NaviGANGenerator)
        self.uses_goals = self.navigan
        self.uses_groups = self.navigan and c.pooling == "group"
        if isinstance(generator, NaviGANGenerator):
            self._init_navigan(generator)
        else:
            self._init_sgan(generator)

    @staticmethod
    def supports(generator: nn.Module) -> TypeGuard[SGANGenerator | NaviGANGenerator]:
        if isinstance(generator, NaviGANGenerator):
            return True
        return isinstance(generator, SGANGenerator) and not generator.config.pool_every_step

    def _init_sgan(self, g: SGANGenerator) -> None:
        self.encoder = _Encoder(g.encoder)
        self.pool = _Pool(g.pool) if g.config.pooling == "pool_net" else None
        self.context = _MLP(g.context)
        cell = _LSTM.of_cell(g.decoder, g.decoder_embed)
        w_o, b_o = _np(g.hidden2pos.weight).T, _np(g.hidden2pos.bias)
        # Decoder state [1, h] (feature-major, a column per agent and sample); the first step
        # also reads the last observed displacement: [1, rel, h]. After it the input is
        # hidden2pos(h), linear in h: folded in.
        self.first_w, self.step_w, self.out_w = _f32(
            _doubled(_with_bias(np.vstack([cell.w_x, cell.w_h]), cell.b).T),
            _doubled(_with_bias(w_o @ cell.w_x + cell.w_h, b_o @ cell.w_x + cell.b).T),
            _with_bias(w_o, b_o).T,
        )

    def _init_navigan(self, g: NaviGANGenerator) -> None:
        c = g.config
        h_enc, hd = c.encoder_h_dim, c.decoder_h_dim
        self.encoders = _Encoder(g.intent_encoder, g.force_encoder)
        self.pool = _Pool(g.pool)
        # The goal embedding feeds the intention MLP's first layer: folded in.
        layer1 = cast(nn.Linear, g.intent_context[0])
        w1, b1 = _np(layer1.weight), _np(layer1.bias)
        w_goal = w1[:, h_enc:] @ _np(g.goal_embed.weight)
        first = (np.vstack([w1[:, :h_enc].T, w_goal.T]), w1[:, h_enc:] @ _np(g.goal_embed.bias) + b1)
        self.intent_context = _MLP(g.intent_context, first=first)
        self.force_context = _MLP(g.force_context)
        # Decoder state (feature-major): [rel (2), goal − pos (2), 1, h_intent (h), h_force (h)].
        intent = _LSTM.of_cell(g.intent_cell, g.intent_embed)
        force = _LSTM.of_cell(g.force_cell, g.force_embed)
        w_oi, b_oi = _np(g.intent_out.weight).T, _np(g.intent_out.bias)
        w_of, b_of = _np(g.force_out.weight).T, _np(g.force_out.bias)
        # The force cell reads force_embed(intent_out(h_intent)): linear in h_intent.
        force_w = _with_bias(np.vstack([w_oi @ force.w_x, force.w_h]), b_oi @ force.w_x + force.b)
        zeros = np.zeros((hd, 2))
        if c.mix == "attention":  # softmax over two logits = sigmoid of their difference
            w_att, b_att = _np(g.attention.weight), _np(g.attention.bias)
            out_w = np.hstack([np.vstack([w_oi, zeros]), np.vstack([zeros, w_of]), (w_att[0] - w_att[1])[:, None]])
            out_b = np.concatenate([b_oi, b_of, [b_att[0] - b_att[1]]])
        else:
            out_w, out_b = np.vstack([w_oi, w_of]), b_oi + b_of
        self.intent_w, self.force_w, self.out_w = _f32(
            _doubled(np.vstack([intent.w_x, intent.b[None], intent.w_h]).T),
            _doubled(force_w.T),
            _with_bias(out_w, out_b).T,
        )

    def displacements(
        self, obs: np.ndarray, noise: np.ndarray, goals: np.ndarray | None = None, same_group: np.ndarray | None = None
    ) -> np.ndarray:
        """(K, P, pred_len, 2) float32 displacements of one scene's P agents, ``obs`` (P, obs_len, 2)
        absolute positions, ``noise`` (K·P, noise_dim) in ``scene_noise`` order, ``goals``
        (P, 2) for Navi-GAN models, ``same_group`` (P, P) bool for group pooling."""
        # The networks see positions only through differences: about the scene's centre, in
        # float32, they stay as precise far from the map's origin as near it.
        # (Cheaper numpy calls than np.mean and batching.displacements: this runs at every plan.)
        origin = obs[:, -1].sum(axis=0) / len(obs)
        obs32 = (obs - origin).astype(np.float32)
        rel_t = np.zeros((obs.shape[1], 2, len(obs)), np.float32)  # (T, 2, P), rel[0] = 0
        rel_t[1:] = (obs[:, 1:] - obs[:, :-1]).transpose(1, 2, 0)
        with one_blas_thread():
            if self.navigan:
                if goals is None:
                    raise ValueError("Navi-GAN models are goal-conditioned: pass goals")
                return self._navigan(obs32, rel_t, noise, _f32(goals - origin)[0], same_group)
            return self._sgan(obs32, rel_t, noise)

    def _sgan(self, obs: np.ndarray, rel_t: np.ndarray, noise: np.ndarray) -> np.ndarray:
        p, t_pred = len(obs), self.config.pred_len
        h = self.encoder(rel_t)
        if self.pool is not None:
            h = np.concatenate([h, self.pool(h, obs[:, -1])], axis=1)
        context = self.context(h)
        k = len(noise) // p
        first = np.concatenate(
            [np.ones((1, k * p), np.float32), np.tile(np.concatenate([rel_t[-1], context.T]), (1, k)), noise.T]
        )
        hs = np.empty((t_pred, 1 + context.shape[1] + noise.shape[1], k * p), np.float32)
        hs[:, 0] = 1
        if jit.AVAILABLE:
            kernels.sgan_decode(self.first_w, first, self.step_w, hs)
        else:
            h, c = _cell(np.dot(self.first_w, first), None, out=hs[0, 1:])
            for t in range(1, t_pred):
                h, c = _cell(np.dot(self.step_w, hs[t - 1]), c, out=hs[t, 1:])
        rel = self.out_w @ hs  # (T, 2, K·P)
        return rel.reshape(t_pred, 2, k, p).transpose(2, 3, 0, 1)

    def _navigan(
        self, obs: np.ndarray, rel_t: np.ndarray, noise: np.ndarray, goals: np.ndarray, same_group: np.ndarray | None
    ) -> np.ndarray:
        c = self.config
        assert isinstance(c, NaviGANConfig) and self.pool is not None  # set by _init_navigan
        if self.uses_groups and same_group is None:
            raise ValueError("group pooling needs the same-group flags")
        p, t_pred, hd = len(obs), c.pred_len, c.decoder_h_dim
        last = obs[:, -1]
        h_both = self.encoders(rel_t)
        h_intent, h_force = h_both[:, : c.encoder_h_dim], h_both[:, c.encoder_h_dim :]
        intent = self.intent_context(np.concatenate([h_intent, goals - last], axis=1))
        weight = group_weights(obs, same_group) if self.uses_groups and same_group is not None else None
        force = self.force_context(np.concatenate([h_force, self.pool(h_force, last, weight)], axis=1))

        k = len(noise) // p
        pos, goal = np.tile(last.T, (1, k)), np.tile(goals.T, (1, k))
        per_agent = np.concatenate([rel_t[-1].T, goals - last, np.ones((p, 1), np.float32), intent, force], axis=1)
        # C order whatever the inputs' (numpy keeps F order for F-ordered inputs): the cells
        # write their outputs into row blocks of it
        state = np.ascontiguousarray(np.concatenate([np.tile(per_agent.T, (1, k)), noise.T]))
        rel, to_goal = state[:2], state[2:4]
        intent_in, hidden = state[: 5 + hd], state[4:]  # hidden: [1, h_intent, h_force]
        out = np.empty((t_pred, 2, k * p), np.float32)
        if jit.AVAILABLE:
            kernels.navigan_decode(
                self.intent_w, self.force_w, self.out_w, state, pos, goal, hd, c.mix == "attention", out
            )
            return out.reshape(t_pred, 2, k, p).transpose(2, 3, 0, 1)
        c_i: np.ndarray | None = None
        c_f: np.ndarray | None = None
        for t in range(t_pred):
            _, c_i = _cell(np.dot(self.intent_w, intent_in), c_i, out=state[5 : 5 + hd])
            _, c_f = _cell(np.dot(self.force_w, hidden), c_f, out=state[5 + hd :])
            mixed = np.dot(self.out_w, hidden)
            if c.mix == "attention":
                np.subtract(mixed[:2], mixed[2:4], out=rel)
                rel *= expit(mixed[4:])
                rel += mixed[2:4]
            else:
                rel[:] = mixed
            pos += rel
            np.subtract(goal, pos, out=to_goal)
            out[t] = rel
        return out.reshape(t_pred, 2, k, p).transpose(2, 3, 0, 1)

    def predict(
        self,
        obs: np.ndarray,
        mask: np.ndarray,
        num_samples: int,
        goals: np.ndarray | None,
        same_group: np.ndarray | None,
        generator: torch.Generator | None,
    ) -> np.ndarray:
        """``GeneratorPredictor.predict`` for one scene, W = 1: obs (1, N, obs_len, 2), mask
        (1, N), goals (1, N, 2), same_group (1, N, N); returns (K, 1, N, pred_len, 2)
        positions, noise drawn from ``generator`` as the torch path draws it."""
        c = self.config
        real = np.asarray(mask[0], bool)
        everyone = bool(real.all())  # the robot's case: no padding to index around
        scene = obs[0] if everyone else obs[0][real]
        if not len(scene):
            return np.zeros((num_samples, 1, len(real), c.pred_len, 2))
        noise = scene_noise(num_samples, len(scene), c.noise_dim, c.noise_type, generator)
        scene_goals = scene_same = None
        if self.uses_goals and goals is not None:  # missing ones: displacements says so
            scene_goals = goals[0] if everyone else goals[0][real]
        if self.uses_groups and same_group is not None:  # missing ones: _navigan says so
            scene_same = np.asarray(same_group[0], bool)
            scene_same = scene_same if everyone else scene_same[np.ix_(real, real)]
        rel = self.displacements(scene, noise, goals=scene_goals, same_group=scene_same)
        positions = scene[:, -1, None, :] + np.cumsum(rel, axis=2)
        if everyone:
            return positions[:, None]
        out = np.zeros((num_samples, 1, len(real), c.pred_len, 2))
        out[:, 0, real] = positions
        return out
