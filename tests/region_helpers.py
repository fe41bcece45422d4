"""Helpers shared by the tests of the compiled kernels (tests/test_fast.py, tests/test_fast_regions.py,
tests/test_fast_capture.py, tests/test_batch_kernels.py): the numpy reference path, the numpy reference margins and
the random and 0-step capturable state batches they are compared on."""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator

import numpy as np

import capturability as cap
from capturability import _arcgeom as ag
from capturability import regions as rg


@contextlib.contextmanager
def numpy_path() -> Iterator[None]:
    """Run the block on the numpy reference path (``CAPTURABILITY_NO_NUMBA=1``), then restore the variable."""
    old = os.environ.get("CAPTURABILITY_NO_NUMBA")
    os.environ["CAPTURABILITY_NO_NUMBA"] = "1"
    try:
        yield
    finally:
        if old is None:
            del os.environ["CAPTURABILITY_NO_NUMBA"]
        else:
            os.environ["CAPTURABILITY_NO_NUMBA"] = old


def numpy_margins(model: cap.GaitModel, state: cap.State, n_max: int) -> np.ndarray:
    """Margins by the numpy reference construction (regions._construction and _arcgeom.area)."""
    n_values = rg._n_values(n_max)
    data, p = rg._construction(model, state, n_values)
    area = ag.area(p)[:, 1:]
    return np.where(data["plane"][:, None], math.pi * model.l_max**2, area).reshape(state.shape + (len(n_values),))


def random_batch(rng: np.random.Generator, n: int, lunge: cap.Lunge, time: float = 0.0) -> cap.State:
    """Random states about the origin (Appendix B scale), every foot yaw, a few times since the step."""
    return cap.State(com=rng.normal(0, 0.1, (n, 2)), com_velocity=rng.normal(0, 0.7, (n, 2)), ankle=rng.normal(0, 0.2, (n, 2)),
                     foot_yaw=rng.uniform(-math.pi, math.pi, n), time_since_step=rng.choice([0.0, 0.1, 0.3, 0.5], n),
                     lunge=lunge, time=time)


def captured_batch(model: cap.GaitModel, rng: np.random.Generator, n: int, lunge: cap.Lunge) -> cap.State:
    """States whose effective ICP sits in the foot: on edges, on vertices, inside, at the ankle."""
    ankle = rng.normal(0, 0.2, (n, 2))
    yaw = rng.uniform(-math.pi, math.pi, n)
    foot = model.foot_or_none
    if foot is None:
        local = np.zeros((n, 2))
    else:
        v = foot.vertices
        i = rng.integers(0, len(v), n)
        t = rng.choice([0.0, 0.0, 0.3, 0.5, 1.0], n)  # vertices, edge points
        local = v[i] + t[:, None] * (np.roll(v, -1, axis=0)[i] - v[i])
        inner = rng.uniform(0, 1, n) < 0.2
        local[inner] = 0.5 * local[inner]  # some interior points
    c, s = np.cos(yaw), np.sin(yaw)
    p = ankle + np.stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1]], -1)
    return cap.State(com=p, com_velocity=np.zeros((n, 2)), ankle=ankle, foot_yaw=yaw,
                     time_since_step=rng.choice([0.0, 0.1, 0.5], n), lunge=lunge)
