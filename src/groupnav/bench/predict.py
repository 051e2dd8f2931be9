"""Predictor benchmark: training iterations per second at batch 64 (sgan, sgan-p) and
inference latency for 1 + {5, 10, 30} agents on one thread, K = 1 and K = 20.

Latency is the median of the full ``Predictor.predict`` call (numpy in, numpy out,
batching included), with the constant-velocity baseline timed the same way in
the same process as the reference. Training uses synthetic batches shaped like
ETH/UCY training batches (64 windows of 12 agents) so no data is needed; the
step is ``groupnav.predict.training.train_step``, the one training uses.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from groupnav.predict.baselines import ConstantVelocityPredictor
from groupnav.predict.batching import make_batch
from groupnav.predict.neural import GeneratorPredictor, build_networks, model_config
from groupnav.predict.training import TrainConfig, train_step

AGENTS = (5, 10, 30)


def _median_s(fn, repeats: int) -> tuple[float, float]:
    """Median wall time and median CPU time of this thread, in seconds.

    On a loaded machine wall time includes waiting for a core; the thread's CPU
    time does not, so both are reported.
    """
    fn()
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
    return float(np.median(wall)), float(np.median(cpu))


def _scene(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    obs = np.cumsum(rng.normal(0, 0.3, size=(1, n, 8, 2)), axis=2)
    return obs, np.ones((1, n), bool)


def _train_iterations_per_s(model: str, iterations: int = 5) -> float:
    rng = np.random.default_rng(0)
    traj = np.cumsum(rng.normal(0, 0.3, size=(64, 12, 16, 2)), axis=2)
    batch = make_batch(traj, np.ones((64, 12), bool), 8)
    g, d = build_networks(model_config(model))
    config = TrainConfig(model=model)
    opt_g, opt_d = torch.optim.Adam(g.parameters(), config.lr_g), torch.optim.Adam(d.parameters(), config.lr_d)
    noise = torch.Generator().manual_seed(0)
    train_step(g, d, opt_g, opt_d, batch, config, noise)
    t0 = time.perf_counter()
    for _ in range(iterations):
        train_step(g, d, opt_g, opt_d, batch, config, noise)
    return iterations / (time.perf_counter() - t0)


def run() -> dict:
    threads = torch.get_num_threads()
    results: dict = {"training_iterations_per_s_batch64": {}, "inference_median_ms_1_thread": {}}
    for model in ("sgan", "sgan-p"):
        results["training_iterations_per_s_batch64"][model] = _train_iterations_per_s(model)
    torch.set_num_threads(1)
    try:
        rng = np.random.default_rng(0)
        cv = ConstantVelocityPredictor()
        for model in ("sgan", "sgan-p"):
            torch.manual_seed(0)
            predictor = GeneratorPredictor(model, build_networks(model_config(model))[0])
            entry = results["inference_median_ms_1_thread"].setdefault(model, {})
            for n in AGENTS:
                obs, mask = _scene(1 + n, rng)
                for k in (1, 20):
                    wall, cpu = _median_s(lambda: predictor.predict(obs, mask, 8, k, rng=np.random.default_rng(0)), 200)
                    entry[f"1+{n}_agents_k{k}"] = {"wall_ms": 1e3 * wall, "cpu_ms": 1e3 * cpu}
        obs, mask = _scene(31, rng)
        wall, cpu = _median_s(lambda: cv.predict(obs, mask, 8, 1), 200)
        results["inference_median_ms_1_thread"]["cv_reference_1+30_agents"] = {"wall_ms": 1e3 * wall, "cpu_ms": 1e3 * cpu}
    finally:
        torch.set_num_threads(threads)
    results["torch_threads_for_training"] = threads
    return results
