"""Evaluate predictors on trajectories of your own, in Social GAN format (frame ped x y).

    python examples/evaluate_on_own_data.py my_scene.txt [more.txt ...]

Same as `groupnav predict eval --model M --test-file F`, through the Python API.
"""

import sys

import numpy as np

from groupnav.data.windows import WindowConfig, load_windows
from groupnav.predict.evaluate import evaluate_predictor
from groupnav.predict.registry import build_predictor

windows = load_windows(sys.argv[1:], WindowConfig(obs_len=8, pred_len=8))
print(f"{windows.num_windows} windows, {windows.num_peds} pedestrian-trajectories")
for name in ("linear", "cv", "cv-s"):
    sums = evaluate_predictor(build_predictor(name), windows, num_samples=20, rng=np.random.default_rng(0))
    print(name, {k: f"{v['ade']:.3f} / {v['fde']:.3f}" for k, v in sums.means().items()})
