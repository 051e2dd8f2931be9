"""Losses of the generative predictors."""

from __future__ import annotations

import torch
import torch.nn.functional as F


def variety_loss(
    pred_rel: torch.Tensor, gt_rel: torch.Tensor, scene: torch.Tensor, num_scenes: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Social GAN's best-of-K L2: per scene, the sample with the lowest squared
    displacement error summed over its pedestrians, normalised by pedestrians × steps;
    summed over scenes.

    ``pred_rel`` (K, P, T, 2), ``gt_rel`` (P, T, 2), ``scene`` (P,). Returns the loss
    and the chosen sample per scene (K indices, for inspection and tests).
    """
    k, _, steps, _ = pred_rel.shape
    per_ped = ((pred_rel - gt_rel[None]) ** 2).sum(dim=(2, 3))  # (K, P)
    per_scene = torch.zeros(k, num_scenes, dtype=per_ped.dtype, device=per_ped.device)
    per_scene.index_add_(1, scene, per_ped)
    counts = torch.bincount(scene, minlength=num_scenes).to(per_ped.dtype) * steps
    best, best_index = per_scene.min(dim=0)
    return (best / counts).sum(), best_index


def smoothed_bce(logits: torch.Tensor, real: bool, generator: torch.Generator | None = None) -> torch.Tensor:
    """BCE against noisy labels, as Social GAN trains: real ~ U(0.7, 1.2), fake ~ U(0, 0.3)."""
    u = torch.rand(logits.shape, generator=generator, device=logits.device, dtype=logits.dtype)
    target = 0.7 + 0.5 * u if real else 0.3 * u
    return F.binary_cross_entropy_with_logits(logits, target)
