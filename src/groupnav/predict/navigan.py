"""Navi-GAN and Group-Navi GAN: goal-conditioned generators with an intention-force
branch and a social/group-force branch (paper §II-B, design.md §5).

- Intention branch: encoder on the observed displacements → MLP with the goal
  offset → decoder, no interaction; at every step it also sees the offset to its
  goal that remains, so it can steer there.
- Force branch: encoder + pooling → MLP → decoder with noise ``n_i ~ N(0, 1)``
  in its initial state (paper Eq. 3: ``[H_i, h_i, n_i]``). Navi-GAN pools with
  Social GAN's pool_net; Group-Navi GAN with group pooling,
  ``h'_j = I_ij · cos(θ_i − θ_j) · h_j`` before the maximum over j (Eq. 1), where
  I_ij comes from ``groupnav.groups`` on the observed window.
- Per output step the intention decoder steps first; the force decoder takes its
  displacement as input; the two displacements are mixed by a learned softmax
  attention over the two hidden states (as the original code), or summed
  (``mix = "sum"``, an ablation); the mix is fed back.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from groupnav.predict.batching import AgentBatch
from groupnav.predict.sgan import NetworkSizes, PoolNet, TrajectoryEncoder, check_choices, draw_noise, mlp

# Below this displacement per 0.4 s step (0.1 m/s) a heading is not defined.
MIN_HEADING_STEP = 0.04


@dataclass
class NaviGANConfig(NetworkSizes):
    """Architecture; sizes follow the Social GAN 20VP generator per branch."""

    noise_type: str = "ped"  # n_i: one draw per agent (paper); "global": one per scene
    pooling: str = "pool_net"  # "pool_net" (Navi-GAN) or "group" (Group-Navi GAN)
    mix: str = "attention"  # "attention" (original code) or "sum" (ablation)

    def __post_init__(self) -> None:
        check_choices(
            self,
            {
                "noise_type": ("global", "ped"),
                "pooling": ("pool_net", "group"),
                "mix": ("attention", "sum"),
                "d_type": ("global", "local"),
            },
        )


def group_pool_weights(batch: AgentBatch) -> torch.Tensor:
    """``I_ij · cos(θ_i − θ_j)`` for every pair of the batch (self-pairs 1), paper Eq. 1.

    Headings come from the last observed displacement. When either agent moves
    slower than 0.1 m/s its heading is undefined, and the weight is I_ij alone:
    group members standing together still belong together.
    """
    if batch.pair_same_group is None:
        raise ValueError("group pooling needs the batch's same-group flags (make_batch(..., same_group=...))")
    # one observed sample: no heading, the weight is I_ij
    vel = batch.obs[:, -1] - batch.obs[:, -2] if batch.obs.shape[1] > 1 else torch.zeros_like(batch.obs[:, 0])
    speed = vel.norm(dim=1)
    si, sj = speed[batch.pair_i], speed[batch.pair_j]
    cos = (vel[batch.pair_i] * vel[batch.pair_j]).sum(1) / (si * sj).clamp_min(1e-12)
    cos = torch.where((si >= MIN_HEADING_STEP) & (sj >= MIN_HEADING_STEP), cos, torch.ones_like(cos))
    member = batch.pair_same_group | (batch.pair_i == batch.pair_j)
    return member.to(cos.dtype) * cos


class NaviGANGenerator(nn.Module):
    uses_goals = True

    def __init__(self, config: NaviGANConfig) -> None:
        super().__init__()
        c = self.config = config
        e, h_enc, h_dec = c.embedding_dim, c.encoder_h_dim, c.decoder_h_dim
        self.intent_encoder = TrajectoryEncoder(e, h_enc)
        self.goal_embed = nn.Linear(2, e)
        self.intent_context = mlp([h_enc + e, c.mlp_dim, h_dec])
        self.force_encoder = TrajectoryEncoder(e, h_enc)
        self.pool = PoolNet(e, h_enc, c.pool_hidden_dim, c.bottleneck_dim)
        self.force_context = mlp([h_enc + c.bottleneck_dim, c.mlp_dim, h_dec - c.noise_dim])
        self.intent_embed = nn.Linear(4, e)  # [last displacement, offset to the goal that remains]
        self.intent_cell = nn.LSTMCell(e, h_dec)
        self.intent_out = nn.Linear(h_dec, 2)
        self.force_embed = nn.Linear(2, e)
        self.force_cell = nn.LSTMCell(e, h_dec)
        self.force_out = nn.Linear(h_dec, 2)
        if c.mix == "attention":
            self.attention = nn.Linear(2 * h_dec, 2)

    def noise(self, batch: AgentBatch, k: int, generator: torch.Generator | None) -> torch.Tensor:
        return draw_noise(batch, k, self.config.noise_dim, self.config.noise_type, generator)

    def encode(self, batch: AgentBatch) -> tuple[torch.Tensor, torch.Tensor]:
        if batch.goals is None:
            raise ValueError("Navi-GAN models are goal-conditioned: the batch needs goals")
        goal_offset = batch.goals - batch.obs[:, -1]
        h_intent = self.intent_encoder(batch.obs_rel)
        intent = self.intent_context(torch.cat([h_intent, self.goal_embed(goal_offset)], dim=1))
        h_force = self.force_encoder(batch.obs_rel)
        weights = group_pool_weights(batch) if self.config.pooling == "group" else None
        pooled = self.pool(h_force, batch.obs[:, -1], batch.pair_i, batch.pair_j, weights)
        force = self.force_context(torch.cat([h_force, pooled], dim=1))
        return intent, force

    def decode(
        self, batch: AgentBatch, context: tuple[torch.Tensor, torch.Tensor], noise: torch.Tensor
    ) -> torch.Tensor:
        c = self.config
        samples = noise.shape[0] // batch.num_agents
        intent, force = context
        h_i = intent.repeat(samples, 1)
        c_i = torch.zeros_like(h_i)
        h_f = torch.cat([force.repeat(samples, 1), noise], dim=1)
        c_f = torch.zeros_like(h_f)
        rel = batch.obs_rel[:, -1].repeat(samples, 1)
        pos = batch.obs[:, -1].repeat(samples, 1)
        assert batch.goals is not None  # goal-conditioned: GeneratorPredictor.predict checks
        goal = batch.goals.repeat(samples, 1)
        out = []
        for _ in range(c.pred_len):
            h_i, c_i = self.intent_cell(self.intent_embed(torch.cat([rel, goal - pos], dim=1)), (h_i, c_i))
            d_intent = self.intent_out(h_i)
            h_f, c_f = self.force_cell(self.force_embed(d_intent), (h_f, c_f))
            d_force = self.force_out(h_f)
            if c.mix == "attention":
                a = torch.softmax(self.attention(torch.cat([h_i, h_f], dim=1)), dim=1)
                rel = a[:, :1] * d_intent + a[:, 1:] * d_force
            else:
                rel = d_intent + d_force
            pos = pos + rel
            out.append(rel)
        return torch.stack(out, dim=1).view(samples, batch.num_agents, c.pred_len, 2)

    def forward(
        self, batch: AgentBatch, num_samples: int = 1, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        return self.decode(batch, self.encode(batch), self.noise(batch, num_samples, generator))
