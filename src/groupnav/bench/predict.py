"""Predictor benchmark: training iterations per second at batch 64 (every neural model) and
one-scene inference latency, reference torch path against the fast path, for 1 + {5,
10, 30} agents on one thread, K = 1 and K = 20.

Latency is the median of the full ``Predictor.predict`` call (numpy in, numpy out),
the two paths timed alternately in the same loop so that a change of machine load
hits both; the speedup is the ratio of the medians. ``fast_alone_ms`` times the fast
path in a loop of its own afterwards (warm caches). For group-navigan the call
includes the group mask: the reference path computes it with the batched classifier
(``detect_groups``), the fast path with ``groupnav.groups.fast``. The scenes are
walkers in a 20 m × 20 m square, half in pairs or triples (``bench.groups``); for
group-navigan a crowd of 31 within about 2 m, every pair inside the classifier's
5 m gate, is the worst case of the mask. ``max_abs_diff_m`` is the largest
difference between the two paths' predicted positions for the same rng. Training
uses synthetic batches shaped like ETH/UCY training batches (64 windows of 12
agents) so no data is needed; the step is ``groupnav.predict.training.train_step``.
"""

from __future__ import annotations

import time

import numpy as np
import torch
from threadpoolctl import threadpool_limits

from groupnav.bench.groups import synthetic_scene
from groupnav.core import jit
from groupnav.groups.api import detect_groups, same_group_matrix
from groupnav.predict.base import constant_velocity_goal
from groupnav.predict.baselines import ConstantVelocityPredictor
from groupnav.predict.batching import make_batch
from groupnav.predict.neural import GeneratorPredictor, build_networks, model_config
from groupnav.predict.training import TrainConfig, train_step

AGENTS = (5, 10, 30)
INTENT_TARGETS_MS = {1: 2.0, 20: 10.0}  # group-intent, 1 + 30 agents, its group mask included
MODELS = ("sgan", "sgan-p", "navigan", "group-navigan")
TARGETS_MS = {("sgan-p", 30, 1): 1.0, ("group-navigan", 30, 1): 2.0}  # fast path, wall, median
REPEATS = {1: 200, 20: 60}


def _timed(fn) -> tuple[float, float]:
    """Wall time and this thread's CPU time of one call: on a loaded machine wall time
    includes waiting for a core, CPU time does not, so both are reported."""
    t0, c0 = time.perf_counter(), time.thread_time()
    fn()
    return time.perf_counter() - t0, time.thread_time() - c0


def _compare(reference, fast, repeats: int) -> dict:
    """Medians (ms) of the two calls timed alternately, and their ratio; then the fast call
    in a loop of its own (warm caches: the torch call between evicts them)."""
    reference(), fast()
    times = np.array([[_timed(reference), _timed(fast)] for _ in range(repeats)])  # (R, path, wall|cpu)
    med = 1e3 * np.median(times, axis=0)
    alone = 1e3 * np.median([_timed(fast) for _ in range(repeats)], axis=0)
    return {
        "reference_ms": {"wall": float(med[0, 0]), "cpu": float(med[0, 1])},
        "fast_ms": {"wall": float(med[1, 0]), "cpu": float(med[1, 1])},
        "fast_alone_ms": {"wall": float(alone[0]), "cpu": float(alone[1])},
        "speedup_wall": float(med[0, 0] / med[1, 0]),
        "speedup_cpu": float(med[0, 1] / med[1, 1]),
    }


def _scene(n: int, crowded: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(1, n, 8, 2) observation, mask and constant-velocity goals of one scene (seeded by n)."""
    rng = np.random.default_rng(n)
    obs = np.cumsum(rng.normal(0, 0.3, size=(n, 8, 2)), axis=1) if crowded else synthetic_scene(rng, n)
    return obs[None], np.ones((1, n), bool), constant_velocity_goal(obs[None], 8)


def _batched_flags(obs: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """I_ij as the batched classifier computes it (the reference path's group mask)."""
    return same_group_matrix(detect_groups(obs, mask)).astype(bool)


def _inference(model: str, n: int, k: int, crowded: bool = False) -> dict:
    torch.manual_seed(0)
    generator = build_networks(model_config(model))[0]
    reference, fast = GeneratorPredictor(model, generator), GeneratorPredictor(model, generator, fast=True)
    obs, mask, goals = _scene(1 + n, crowded)
    groups = reference.uses_groups

    # One generator per path for the whole run, as a robot keeps one (building one per call
    # would add 25 µs to every call): the two advance in step, so they draw the same noise.
    rngs = {"reference": np.random.default_rng(0), "fast": np.random.default_rng(0)}

    def run_reference() -> np.ndarray:
        flags = _batched_flags(obs, mask) if groups else None
        return reference.predict(obs, mask, 8, k, goals=goals, rng=rngs["reference"], same_group=flags)

    def run_fast() -> np.ndarray:
        return fast.predict(obs, mask, 8, k, goals=goals, rng=rngs["fast"])

    entry = _compare(run_reference, run_fast, REPEATS[k])
    # the fast path alone has drawn more noise by now: compare on two fresh, equal streams
    rngs["reference"], rngs["fast"] = np.random.default_rng(1), np.random.default_rng(1)
    entry["max_abs_diff_m"] = float(np.abs(run_reference() - run_fast()).max())
    target = TARGETS_MS.get((model, n, k))
    if target is not None and not crowded:
        entry["target_ms"] = target
        entry["target_met_wall"] = bool(entry["fast_ms"]["wall"] <= target)
    return entry


def _train_iterations_per_s(model: str, iterations: int = 5) -> float:
    rng = np.random.default_rng(0)
    traj = np.cumsum(rng.normal(0, 0.3, size=(64, 12, 16, 2)), axis=2)
    same = rng.random((64, 12, 12)) < 0.2
    batch = make_batch(
        traj, np.ones((64, 12), bool), 8, goals=traj[:, :, -1], same_group=same | same.transpose(0, 2, 1)
    )
    g, d = build_networks(model_config(model))
    config = TrainConfig(model=model)
    opt_g, opt_d = torch.optim.Adam(g.parameters(), config.lr_g), torch.optim.Adam(d.parameters(), config.lr_d)
    noise = torch.Generator().manual_seed(0)
    train_step(g, d, opt_g, opt_d, batch, config, noise)
    t0 = time.perf_counter()
    for _ in range(iterations):
        train_step(g, d, opt_g, opt_d, batch, config, noise)
    return iterations / (time.perf_counter() - t0)


def _intent_latency() -> dict:
    """group-intent (untrained weights: the cost does not depend on their values) on one scene
    of 1 + 30 agents, the group mask from the one-scene classifier included, K = 1 and 20."""
    from groupnav.predict.intent import IntentConfig, IntentNet, IntentPredictor
    from groupnav.predict.neural import same_group_flags

    torch.manual_seed(0)
    predictor = IntentPredictor(IntentNet(IntentConfig()))
    obs, mask, _ = _scene(31)
    rng = np.random.default_rng(0)
    out = {}
    for k, target in INTENT_TARGETS_MS.items():

        def call(k=k) -> None:
            predictor.predict(obs, mask, 8, k, rng=rng, same_group=same_group_flags(obs, mask))

        call()
        wall, cpu = 1e3 * np.median([_timed(call) for _ in range(REPEATS[k])], axis=0)
        out[f"1+30_agents_k{k}"] = {
            "wall_ms": float(wall),
            "cpu_ms": float(cpu),
            "target_ms": target,
            "target_met_wall": bool(wall <= target),
        }
    return out


def run() -> dict:
    threads = torch.get_num_threads()
    results: dict = {"training_iterations_per_s_batch64": {}, "inference_median_ms_1_thread": {}}
    for model in MODELS:
        results["training_iterations_per_s_batch64"][model] = _train_iterations_per_s(model)
    inference = results["inference_median_ms_1_thread"]
    torch.set_num_threads(1)
    try:
        with threadpool_limits(1):
            for model in MODELS:
                entry = inference.setdefault(model, {})
                for n in AGENTS:
                    for k in (1, 20):
                        entry[f"1+{n}_agents_k{k}"] = _inference(model, n, k)
            inference["group-navigan"]["1+30_agents_k1_all_pairs_in_gate"] = _inference(
                "group-navigan", 30, 1, crowded=True
            )
            obs, mask, _ = _scene(31)
            cv = ConstantVelocityPredictor()
            wall, cpu = np.median([_timed(lambda: cv.predict(obs, mask, 8, 1)) for _ in range(200)], axis=0)
            inference["cv_reference_1+30_agents"] = {"wall_ms": 1e3 * wall, "cpu_ms": 1e3 * cpu}
            inference["group-intent"] = _intent_latency()
    finally:
        torch.set_num_threads(threads)
    results["torch_threads_for_training"] = threads
    results["fast_path_kernels"] = "numba" if jit.AVAILABLE else "numpy (pip install groupnav[fast] for numba)"
    return results
