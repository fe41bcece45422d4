r"""The study kinds: what one chunk computes, and the summary of a whole study.

Each kind maps a spec and a chunk index to a :class:`pandas.DataFrame` (the rows of that
chunk) through a pure function of ``(spec, index)``: the random numbers of chunk ``i``
come from ``numpy.random.SeedSequence(spec.seed, spawn_key=(i,))``, so a chunk gives the
same bits on any worker, in any order, after any resume. The work inside a chunk goes
through the library's batch API (``model.steps_to_capture(state_batch)``, states with
``(..., 2)`` fields) wherever the computation allows it.

* **sweep** — one row per parameter point and model: d_0 … d_N and d_∞ (eq. 16–17, 26,
  45b, 47), and for given states their steps to capture and N-step capturability margins
  (m², Sec. 8). :func:`tradeoff_curve` turns a grid into the trade-off curves of Sec. 9.1.
* **basin** — one row per grid cell and model: ``model`` (categorical), ``cell`` (the flat
  cell number, C order of the spec's axes) and ``steps`` (int64) as coded by
  :meth:`~capturability.GaitModel.steps_to_capture` (-1 not capturable, ``INFINITE_STEPS``).
* **monte_carlo** — one row per push, model and controller: the simulated outcome
  (:func:`~capturability.simulate`; for the ``minimum_step`` controller without parameter
  uncertainty the same simulation vectorised over the chunk,
  :func:`.batchsim.simulate_pushes`) and the theory's prediction for the state just after
  the push (``predicted_steps``).
* **gait** — registered; refused while ``capturability.gait`` is missing.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Mapping
from types import ModuleType
from typing import Any

import numpy as np
import pandas as pd

from ..models import INFINITE_STEPS, NOT_CAPTURABLE
from ..state import Lunge, State
from .spec import BasinSpec, GaitSpec, MonteCarloSpec, StudySpec, StudySpecError, SweepSpec, TradeOff

__all__ = ["KINDS", "chunk_rng", "gait_module", "n_chunks", "run_chunk", "summarize", "tradeoff_curve",
           "wilson_interval", "clopper_pearson"]


def chunk_rng(seed: int, index: int) -> np.random.Generator:
    """The random generator of chunk ``index``: ``SeedSequence(seed, spawn_key=(index,))``."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(index),)))


def _chunk_range(spec: StudySpec, k: int) -> tuple[int, int]:
    start = k * spec.chunk_size
    return start, min(spec.n_items(), start + spec.chunk_size)


def n_chunks(spec: StudySpec) -> int:
    """Number of chunks of a study (basins: one set of chunks per model)."""
    per = -(-spec.n_items() // spec.chunk_size)
    return per * spec.chunk_factor()


def _unit(a: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(a), np.sin(a)], axis=-1)


def _yaws(model: Any, direction: np.ndarray) -> np.ndarray:
    foot = model.foot_or_none
    if foot is None:
        return np.zeros_like(direction)
    return np.asarray(foot.optimal_yaw(direction), dtype=float)


# --------------------------------------------------------------------------- sweep

def sweep_points(spec: SweepSpec, index: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Point numbers and parameter values (as in the spec) of chunk ``index``."""
    start, stop = _chunk_range(spec, index)
    names = list(spec.parameters)
    if spec.mode == "grid":
        idx = np.arange(start, stop)
        grids = [spec.parameters[p].grid() for p in names]
        multi = np.unravel_index(idx, [len(g) for g in grids])
        return idx, {p: g[m] for p, g, m in zip(names, grids, multi, strict=True)}
    rng = chunk_rng(spec.seed, index)
    return np.arange(start, stop), {p: spec.parameters[p].draw(rng, stop - start) for p in names}


def _state_batch(spec_states: tuple[dict[str, Any], ...], model: Any) -> State:
    com = np.array([s["com"] for s in spec_states], dtype=float)
    vel = np.array([s["com_velocity"] for s in spec_states], dtype=float)
    ankle = np.array([s.get("ankle", (0.0, 0.0)) for s in spec_states], dtype=float)
    icp = com + vel / model.omega0 - ankle
    yaw = np.array([float(_yaws(model, np.array(math.atan2(icp[i, 1], icp[i, 0]))))
                    if s.get("foot_yaw", "toward_icp") == "toward_icp" else float(s["foot_yaw"])
                    for i, s in enumerate(spec_states)])
    tss = np.array([s.get("time_since_step", 0.0) for s in spec_states], dtype=float)
    lunges = {s.get("lunge", "available") for s in spec_states}
    if len(lunges) > 1:  # one lunge status per batch (a State field, not an array)
        raise StudySpecError("sweep.states", "all states of a sweep must have the same lunge status")
    return State(com=com, com_velocity=vel, ankle=ankle, foot_yaw=yaw, time_since_step=tss, lunge=Lunge(lunges.pop()))


def run_sweep_chunk(spec: SweepSpec, index: int) -> pd.DataFrame:
    points, values = sweep_points(spec, index)
    cols: dict[str, list[Any]] = {}

    def put(k: str, v: Any) -> None:
        cols.setdefault(k, []).append(v)

    levels = [float(n) for n in range(1, spec.n_max + 1)] + [math.inf]
    for j, point in enumerate(points):
        at = {p: float(values[p][j]) for p in spec.parameters}
        for m in spec.models_at(at):
            put("point", int(point))
            put("model", m.name)
            for p in spec.parameters:
                put(p, at[p])
            for name, val in (("z0_m", m.z0), ("l_max_m", m.l_max), ("dt_step_s", m.dt_step), ("r_max_m", m.r_max),
                              ("lunge_m", m.lunge_offset_max), ("omega0", m.omega0)):
                put(name, float(val))
            lim = m.capture_limits(spec.n_max)
            for i, d in enumerate(lim.d_n):
                put(f"d_{i}", float(d))
            put("d_inf", float(lim.d_inf))
            if spec.states:
                batch = _state_batch(spec.states, m)
                steps = np.asarray(m.steps_to_capture(batch), dtype=np.int64)
                regions = m.capture_regions(batch, n_max=spec.n_max) if spec.n_max >= 1 else None
                for s in range(len(spec.states)):
                    put(f"s{s}_steps", int(steps[s]))
                    for n in levels:
                        tag = "inf" if math.isinf(n) else str(int(n))
                        put(f"s{s}_margin_{tag}", float(np.asarray(regions.margin(n))[s]) if regions is not None else 0.0)
    return pd.DataFrame(cols)


def tradeoff_curve(spec: SweepSpec, table: pd.DataFrame, t: TradeOff) -> pd.DataFrame:
    r"""Trade-off curve of a grid sweep (Sec. 9.1): for every value of ``t.vary``, the value of
    ``t.compensate`` that keeps ``t.keep`` at its value at the base point, the other swept
    parameters held at their base value.

    Found by linear interpolation of ``t.keep`` along the grid line of ``t.compensate``; this
    is exact when the kept limit is affine in the compensating parameter, as
    :math:`d_N` and :math:`d_\infty` are in :math:`l_{max}` and in :math:`r_{max}` (the foot
    scale), eq. (26a)–(26b), (47). NaN where the grid line does not bracket the target.
    Columns: ``t.vary``, ``required`` (the compensating value), ``increase`` (required/base − 1).
    """
    sub = table[table["model"] == t.model]
    for p in spec.parameters:
        if p not in (t.vary, t.compensate):
            sub = sub[sub[p] == spec.base_value(p)]
    bv, bc = spec.base_value(t.vary), spec.base_value(t.compensate)
    base_rows = sub[(sub[t.vary] == bv) & (sub[t.compensate] == bc)]
    if base_rows.empty:
        raise StudySpecError("sweep.tradeoff", f"the grid has no base point ({t.vary} = {bv}, {t.compensate} = {bc})")
    target = float(base_rows[t.keep].iloc[0])
    out_v, out_r = [], []
    for v, grp in sub.groupby(t.vary, sort=True):
        g = grp.sort_values(t.compensate)
        x = g[t.compensate].to_numpy(float)
        y = g[t.keep].to_numpy(float)
        need = math.nan
        if len(x) >= 2 and np.all(np.diff(y) > 0) and y[0] <= target <= y[-1]:
            need = float(np.interp(target, y, x))
        elif len(x) >= 1 and np.any(y == target):
            need = float(x[np.flatnonzero(y == target)[0]])
        out_v.append(float(v))  # type: ignore[arg-type]
        out_r.append(need)
    res = pd.DataFrame({t.vary: out_v, "required": out_r})
    res["increase"] = res["required"] / bc - 1.0
    return res


# --------------------------------------------------------------------------- basin

def basin_axes(spec: BasinSpec) -> dict[str, np.ndarray]:
    return {a: r.grid() for a, r in spec.axes.items()}


def basin_cells(spec: BasinSpec, index: int) -> tuple[int, np.ndarray]:
    """(model index, flat cell numbers) of chunk ``index``."""
    per = -(-spec.n_items() // spec.chunk_size)
    mi, k = divmod(index, per)
    start, stop = _chunk_range(spec, k)
    return mi, np.arange(start, stop, dtype=np.int64)


def grid_values(grids: list[np.ndarray], start: int, stop: int) -> list[np.ndarray]:
    """The values of every axis at the flat cells ``start … stop-1`` of the C-ordered grid ``grids``.

    The same as ``[g[i] for g, i in zip(grids, np.unravel_index(np.arange(start, stop), shape))]``
    without the integer divisions of every cell (a run of cells is a repeat of blocks): the
    last axis is a slice of the tiled grid, an axis of stride s repeats each value s times.
    """
    shape = [len(g) for g in grids]
    n = stop - start
    strides = [math.prod(shape[k + 1:]) for k in range(len(shape))]
    out = []
    for g, m, s in zip(grids, shape, strides, strict=True):
        if s == 1:
            off = start % m
            out.append(np.tile(g, -(-(off + n) // m))[off:off + n])
            continue
        b0, b1 = start // s, (stop - 1) // s
        blocks = np.arange(b0, b1 + 1, dtype=np.int64)
        counts = np.full(len(blocks), s, dtype=np.int64)
        counts[0] = min((b0 + 1) * s, stop) - start
        if b1 > b0:
            counts[-1] = stop - b1 * s
        out.append(np.repeat(g[blocks % m], counts))
    return out


def basin_states(spec: BasinSpec, model: Any, cells: np.ndarray | range) -> State:
    """The states of the given cells for ``model`` (ankle at the origin).

    ``cells``: flat cell numbers, or a :class:`range` of them with step 1 (a chunk, whose grid
    values :func:`grid_values` finds without dividing every cell number). Only the grid axes of
    the spec become arrays (length ``len(cells)``); the fields that do not vary (no velocity
    axis, no ``time_since_step`` axis, a fixed ``foot_yaw``, any yaw of a point foot) stay
    scalars that the batch API broadcasts.
    """
    axes = basin_axes(spec)
    if isinstance(cells, range) and cells.step == 1:
        values = grid_values(list(axes.values()), cells.start, cells.stop) if len(cells) else [g[:0] for g in axes.values()]
    else:
        flat = np.asarray(cells, dtype=np.int64)
        values = [g[m] for g, m in zip(axes.values(), np.unravel_index(flat, spec.shape()), strict=True)]
    vals = dict(zip(axes, values, strict=True))
    n = len(cells)
    w = model.omega0
    has_v = "com_vx" in vals or "com_vy" in vals
    com = np.empty((n, 2))
    vel: Any = (0.0, 0.0)
    if has_v:
        zero = np.zeros(n)
        vx, vy = vals.get("com_vx", zero), vals.get("com_vy", zero)
        vel = np.stack([vx, vy], axis=-1)
        for j, (c, v) in enumerate((("x", vx), ("y", vy))):
            com[:, j] = vals[f"icp_{c}"] - v / w if f"icp_{c}" in vals else vals.get(f"com_{c}", 0.0)
    else:  # the CoM at rest on the ICP (bit-identical to icp - 0 / w)
        for j, c in enumerate(("x", "y")):
            com[:, j] = vals.get(f"icp_{c}", vals.get(f"com_{c}", 0.0))
    yaw: Any
    if spec.foot_yaw != "toward_icp":
        yaw = float(spec.foot_yaw)
    elif model.foot_or_none is None:
        yaw = 0.0  # ignored by a point foot
    else:
        icp = com + vel / w if has_v else com
        yaw = _yaws(model, np.arctan2(icp[:, 1], icp[:, 0]))
    return State(com=com, com_velocity=vel, foot_yaw=yaw, time_since_step=vals.get("time_since_step", 0.0),
                 lunge=Lunge(spec.lunge))  # type: ignore[arg-type]


#: Cells per block inside a basin chunk: the block's state arrays (about ten of 8 bytes per cell)
#: stay in a core's cache instead of streaming through main memory. With whole 250,000-cell
#: chunks two workers on two cores spent 1.24-1.37x the CPU per cell of one (memory
#: contention, ``bench/studies.py``); the results are the same (each cell is computed alone).
BASIN_BLOCK = 65_536


def run_basin_chunk(spec: BasinSpec, index: int) -> pd.DataFrame:
    """Rows ``model`` (categorical: one name per chunk), ``cell`` (flat cell number, int64) and ``steps``
    (int64, :meth:`~capturability.GaitModel.steps_to_capture`'s codes) of basin chunk ``index``."""
    mi, cells = basin_cells(spec, index)
    model = spec.model.models()[mi]
    start = int(cells[0]) if len(cells) else 0  # basin_cells: consecutive numbers
    steps = np.empty(len(cells), dtype=np.int64)
    for b in range(0, len(cells), BASIN_BLOCK):  # cache-sized blocks: the states never reach main memory
        run = range(start + b, start + min(b + BASIN_BLOCK, len(cells)))
        steps[b:b + len(run)] = np.asarray(model.steps_to_capture(basin_states(spec, model, run))).reshape(-1)
    name = pd.Categorical.from_codes(np.zeros(len(cells), dtype=np.int8), categories=[model.name])
    return pd.DataFrame({"model": name, "cell": cells, "steps": steps}, copy=False)


# --------------------------------------------------------------------------- Monte Carlo

def make_controller(name: str) -> Any:
    """A fresh controller from its spec name (``minimum_step``, ``capture_region[:N]``)."""
    from ..controllers import CaptureRegionStepper, MinimumStepCapture

    if name == "minimum_step":
        return MinimumStepCapture()
    n: Any = 1
    if ":" in name:
        tail = name.split(":", 1)[1]
        n = math.inf if tail == "inf" else int(tail)
    return CaptureRegionStepper(n=n)


def mc_draws(spec: MonteCarloSpec, index: int) -> dict[str, np.ndarray]:
    """The random pushes (and parameter factors) of chunk ``index``."""
    start, stop = _chunk_range(spec, index)
    n = stop - start
    rng = chunk_rng(spec.seed, index)
    out = {"push": np.arange(start, stop, dtype=np.int64), "impulse": spec.impulse.draw(rng, n),
           "direction": spec.direction.draw(rng, n), "time": spec.time.draw(rng, n)}
    for p in sorted(spec.uncertainty):
        u = spec.uncertainty[p]
        out[f"factor_{p}"] = rng.uniform(1.0 - u, 1.0 + u, n)
    return out


def uses_batch(spec: MonteCarloSpec, controller: str) -> bool:
    """Whether the pushes of ``controller`` go through the vectorised simulation
    (:func:`.batchsim.simulate_pushes`): ``simulator = "auto"``, the ``minimum_step``
    controller and no parameter uncertainty (one model for every push)."""
    return spec.simulator == "auto" and controller == "minimum_step" and not spec.uncertainty


def _batch_outcomes(spec: MonteCarloSpec, model: Any, d: Mapping[str, np.ndarray], toe: np.ndarray,
                    duration: float) -> dict[str, np.ndarray]:
    from .batchsim import simulate_pushes

    impulse = d["impulse"][:, None] * _unit(d["direction"])
    return simulate_pushes(model, impulse, _yaws(model, toe), d["time"], duration, control_dt=spec.control_dt,
                           fall_check_dt=max(spec.control_dt, 0.05))


def _scalar_outcomes(spec: MonteCarloSpec, models: list[Any], ctrl: str, d: Mapping[str, np.ndarray], toe: np.ndarray,
                     duration: float) -> dict[str, np.ndarray]:
    """One :func:`capturability.simulate` per push (``models[j]``: the model of push ``j``)."""
    from ..simulation import Push, simulate

    n = len(models)
    out: dict[str, np.ndarray] = {"steps": np.zeros(n, dtype=np.int64), "captured": np.zeros(n, dtype=bool),
                                  "fell": np.zeros(n, dtype=bool), "capture_time": np.full(n, math.nan)}
    for j, m in enumerate(models):
        s0 = State(com=(0.0, 0.0), com_velocity=(0.0, 0.0), foot_yaw=float(_yaws(m, toe[j])),
                   time_since_step=float(d["time"][j]))
        push = Push(0.0, impulse=float(d["impulse"][j]) * _unit(d["direction"][j]))
        tr = simulate(m, s0, make_controller(ctrl), duration, [push], control_dt=spec.control_dt,
                      dt_sample=duration, fall_check_dt=max(spec.control_dt, 0.05), stop_on_capture=True,
                      after_fall=0.0)
        out["steps"][j] = tr.n_steps
        out["captured"][j] = tr.captured
        out["fell"][j] = tr.fell
        out["capture_time"][j] = tr.capture_time if tr.capture_time is not None else math.nan
    return out


def run_mc_chunk(spec: MonteCarloSpec, index: int) -> pd.DataFrame:
    d = mc_draws(spec, index)
    n = len(d["push"])
    factor_keys = [k for k in d if k.startswith("factor_")]
    nominal = spec.models_at({})
    duration = spec.sim_duration()
    rows: dict[str, list[Any]] = {}
    per_push = [spec.models_at({k[len("factor_"):]: float(d[k][j]) for k in factor_keys}) if factor_keys else nominal
                for j in range(n)]
    for mi, name in enumerate(spec.model.variants):
        toe = d["direction"] if spec.toe_direction == "push" else np.full(n, float(spec.toe_direction))
        # the theory's prediction for the state just after the push (batch API when the model is shared)
        if factor_keys:
            pred = []
            for j in range(n):
                m = per_push[j][mi]
                st = State(com=np.zeros((1, 2)), com_velocity=(d["impulse"][j] / m.mass_value * _unit(d["direction"][j]))[None],
                           foot_yaw=_yaws(m, toe[j:j + 1]), time_since_step=d["time"][j:j + 1])
                pred.append(int(np.asarray(m.steps_to_capture(st)).reshape(-1)[0]))
            predicted = np.asarray(pred, dtype=np.int64)
        else:
            m = nominal[mi]
            batch = State(com=np.zeros((n, 2)), com_velocity=(d["impulse"] / m.mass_value)[:, None] * _unit(d["direction"]),
                          foot_yaw=_yaws(m, toe), time_since_step=d["time"])
            predicted = np.asarray(m.steps_to_capture(batch), dtype=np.int64).reshape(-1)
        for ctrl in spec.controllers:
            if uses_batch(spec, ctrl):
                out = _batch_outcomes(spec, nominal[mi], d, toe, duration)
            else:
                out = _scalar_outcomes(spec, [p[mi] for p in per_push], ctrl, d, toe, duration)
            rows.setdefault("push", []).extend(d["push"].tolist())
            rows.setdefault("model", []).extend([name] * n)
            rows.setdefault("controller", []).extend([ctrl] * n)
            for k in ("impulse", "direction", "time", *factor_keys):
                rows.setdefault(k, []).extend(np.asarray(d[k], dtype=float).tolist())
            rows.setdefault("predicted_steps", []).extend(predicted.astype(np.int64).tolist())
            rows.setdefault("steps", []).extend(np.asarray(out["steps"], dtype=np.int64).tolist())
            rows.setdefault("captured", []).extend(np.asarray(out["captured"], dtype=bool).tolist())
            rows.setdefault("fell", []).extend(np.asarray(out["fell"], dtype=bool).tolist())
            rows.setdefault("capture_time", []).extend(np.asarray(out["capture_time"], dtype=float).tolist())
    df = pd.DataFrame(rows)
    return df.astype({"model": "string", "controller": "string"})


def wilson_interval(k: Any, n: Any, z: float = 1.959963984540054) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of a binomial proportion k/n (default 95 %)."""
    k = np.asarray(k, dtype=float)
    n = np.asarray(n, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        den = 1 + z**2 / n
        centre = (p + z**2 / (2 * n)) / den
        half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / den
    return centre - half, centre + half


def clopper_pearson(k: Any, n: Any, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Exact (Clopper–Pearson) binomial confidence interval of k/n."""
    from scipy.stats import beta

    k = np.asarray(k, dtype=float)
    n = np.asarray(n, dtype=float)
    a = (1 - level) / 2
    with np.errstate(invalid="ignore"):
        lo = np.where(k > 0, beta.ppf(a, k, n - k + 1), 0.0)
        hi = np.where(k < n, beta.ppf(1 - a, k + 1, n - k), 1.0)
    return lo, hi


def success(table: pd.DataFrame, n: int) -> np.ndarray:
    """Whether each push was recovered (captured) in at most ``n`` steps."""
    return (table["captured"].to_numpy(bool) & (table["steps"].to_numpy() <= n))


def agreement(table: pd.DataFrame, n_max: int) -> float:
    """Fraction of pushes whose simulated outcome is the theory's: a push predicted to need
    N <= ``n_max`` steps is captured in exactly N steps; any other push (more steps, only
    infinitely many, or not capturable) is not recovered within ``n_max`` steps."""
    pred = table["predicted_steps"].to_numpy()
    inside = (pred >= 0) & (pred <= n_max)
    exact = table["captured"].to_numpy(bool) & (table["steps"].to_numpy() == pred)
    return float(np.mean(np.where(inside, exact, ~success(table, n_max)))) if len(table) else math.nan


def thresholds(spec: MonteCarloSpec) -> dict[str, dict[str, float]]:
    """The theory's push thresholds :math:`p_N = m\\omega_0 d_N` (N s) of the nominal models, N = 0 … n_max, ∞."""
    out = {}
    for m in spec.models_at({}):
        s = m.mass_value * m.omega0
        row = {str(i): s * m.capture_limit(i) for i in range(spec.n_max + 1)}
        row["inf"] = s * m.capture_limit_inf()
        out[m.name] = row
    return out


def success_curve(spec: MonteCarloSpec, table: pd.DataFrame, n: int, bins: int | None = None) -> pd.DataFrame:
    """Success probability against impulse (binned) with 95 % Clopper–Pearson intervals, for budget ``n``."""
    lo, hi = spec.impulse.bounds()
    edges = np.linspace(lo, hi, (bins or spec.bins) + 1)
    imp = table["impulse"].to_numpy(float)
    ok = success(table, n)
    which = np.clip(np.searchsorted(edges, imp, side="right") - 1, 0, len(edges) - 2)
    count = np.bincount(which, minlength=len(edges) - 1)
    hits = np.bincount(which, weights=ok.astype(float), minlength=len(edges) - 1)
    cl, ch = clopper_pearson(hits, count)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = hits / count
    return pd.DataFrame({"impulse": 0.5 * (edges[:-1] + edges[1:]), "lo": edges[:-1], "hi": edges[1:], "n": count,
                         "k": hits.astype(int), "p": p, "ci_lo": cl, "ci_hi": ch})


def crossing(curve: pd.DataFrame) -> float:
    """Impulse at which a binned success curve first drops through 0.5 (linear interpolation); NaN if never."""
    c = curve[curve["n"] > 0]
    x, p = c["impulse"].to_numpy(float), c["p"].to_numpy(float)
    for i in range(len(p) - 1):
        if p[i] >= 0.5 > p[i + 1]:
            return float(x[i] + (p[i] - 0.5) / (p[i] - p[i + 1]) * (x[i + 1] - x[i]))
    return math.nan


def success_near(table: pd.DataFrame, n: int, centre: float, half_width: float) -> dict[str, float]:
    """Successes among pushes with impulse within ``half_width`` of ``centre`` (N s), with a Wilson 95 % interval."""
    imp = table["impulse"].to_numpy(float)
    sel = np.abs(imp - centre) <= half_width
    k, cnt = int(success(table[sel], n).sum()), int(sel.sum())
    lo, hi = wilson_interval(k, cnt)
    return {"n": cnt, "k": k, "p": k / cnt if cnt else math.nan, "ci_lo": float(lo), "ci_hi": float(hi)}


# --------------------------------------------------------------------------- gait

def gait_module() -> ModuleType:
    """``capturability.gait``, or :class:`StudySpecError` with a clear message when it is not there."""
    try:
        return importlib.import_module("capturability.gait")
    except ImportError as exc:
        raise StudySpecError("kind", "the gait data set study needs the motion-capture module capturability.gait, "
                                     "which is not part of this installation yet (issue 10); the other kinds "
                                     "(sweep, basin, monte_carlo) work") from exc


def _gait_rows(mod: ModuleType, path: str) -> pd.DataFrame:
    """One trial through the motion-capture analysis: ``gait.folder.analyse_one`` (one row per step, an
    ``error`` row for a trial that cannot be analysed) or else ``gait.analyse(path).to_dataframe()``."""
    try:
        folder = importlib.import_module("capturability.gait.folder")
    except ImportError:
        folder = None
    one = getattr(folder, "analyse_one", None)
    if callable(one):
        rows, _ = one(path)
        return pd.DataFrame(rows)
    fn = getattr(mod, "analyse", None) or getattr(mod, "analyze", None)
    if not callable(fn):
        raise StudySpecError("kind", "capturability.gait has neither gait.folder.analyse_one nor gait.analyse, "
                                     "which the gait data set study calls")
    df = fn(path).to_dataframe()
    df["file"] = path
    return df


def run_gait_chunk(spec: GaitSpec, index: int) -> pd.DataFrame:
    mod = gait_module()
    start, stop = _chunk_range(spec, index)
    frames = [_gait_rows(mod, str(f)) for f in spec.files()[start:stop]]
    frames = [f for f in frames if len(f)]
    if not frames:
        return pd.DataFrame({"file": pd.Series([], dtype="string")})
    return pd.concat(frames, ignore_index=True)


# --------------------------------------------------------------------------- registry and summaries

KINDS: dict[str, Callable[[Any, int], pd.DataFrame]] = {
    "sweep": run_sweep_chunk, "basin": run_basin_chunk, "monte_carlo": run_mc_chunk, "gait": run_gait_chunk}


def run_chunk(spec: StudySpec, index: int) -> pd.DataFrame:
    """The rows of chunk ``index`` of ``spec`` (a pure function of its arguments)."""
    if not 0 <= index < n_chunks(spec):
        raise StudySpecError("chunk", f"chunk index must be in [0, {n_chunks(spec)}) (got {index})")
    return KINDS[spec.kind](spec, index)


def _steps_label(v: int) -> str:
    if v == NOT_CAPTURABLE:
        return "not_capturable"
    if v == INFINITE_STEPS:
        return "inf"
    return str(v)


def summarize(spec: StudySpec, table: pd.DataFrame) -> dict[str, Any]:
    """A JSON-ready summary of a finished study."""
    out: dict[str, Any] = {"kind": spec.kind, "name": spec.name, "rows": len(table)}
    if isinstance(spec, SweepSpec):
        out["models"] = {}
        for name, g in table.groupby("model", sort=False):
            out["models"][str(name)] = {"points": len(g), "d_inf_min": float(g["d_inf"].min()),
                                        "d_inf_max": float(g["d_inf"].max())}
        curves = []
        for t in spec.tradeoff:
            c = tradeoff_curve(spec, table, t)
            curves.append({**t.__dict__, "curve": c.to_dict(orient="list")})
        out["tradeoff"] = curves
    elif isinstance(spec, BasinSpec):
        out["models"] = {}
        for name, g in table.groupby("model", sort=False):
            vals, counts = np.unique(g["steps"].to_numpy(), return_counts=True)
            out["models"][str(name)] = {_steps_label(int(v)): int(c) for v, c in zip(vals, counts, strict=True)}
        out["cell_area"] = basin_cell_area(spec)
    elif isinstance(spec, MonteCarloSpec):
        th = thresholds(spec)
        out["thresholds_Ns"] = th
        res = []
        for (name, ctrl), g in table.groupby(["model", "controller"], sort=False):
            agree = agreement(g, spec.n_max)
            per_n = {}
            for n in range(1, spec.n_max + 1):
                cur = success_curve(spec, g, n)
                per_n[str(n)] = {"threshold": th[str(name)][str(n)], "crossing": crossing(cur),
                                 "success": float(success(g, n).mean())}
            res.append({"model": str(name), "controller": str(ctrl), "pushes": len(g),
                        "agreement_with_theory": agree, "budgets": per_n})
        out["results"] = res
    return out


def basin_cell_area(spec: BasinSpec) -> float | None:
    """Area (m²) of one cell in the ICP/CoM plane when both x and y are grid axes; else None."""
    ax = [a for a in ("icp_x", "com_x") if a in spec.axes]
    ay = [a for a in ("icp_y", "com_y") if a in spec.axes]
    if not ax or not ay:
        return None
    gx, gy = spec.axes[ax[0]].grid(), spec.axes[ay[0]].grid()
    if len(gx) < 2 or len(gy) < 2:
        return None
    return float((gx[-1] - gx[0]) / (len(gx) - 1) * (gy[-1] - gy[0]) / (len(gy) - 1))


def describe(summary: Mapping[str, Any]) -> str:
    """Plain-text rendering of :func:`summarize`."""
    lines = [f"study {summary['name']} ({summary['kind']}): {summary['rows']} rows"]
    kind = summary["kind"]
    if kind == "sweep":
        for t in summary.get("tradeoff", []):
            c = t["curve"]
            lines.append(f"trade-off ({t['model']}): {t['compensate']} needed to keep {t['keep']} when {t['vary']} changes")
            for v, r, inc in zip(c[t["vary"]], c["required"], c["increase"], strict=True):
                lines.append(f"  {t['vary']} = {v:8.4f}  ->  {t['compensate']} = {r:8.4f}  ({100 * inc:+7.2f} %)")
    elif kind == "basin":
        for name, counts in summary["models"].items():
            lines.append(f"  {name:26s} " + ", ".join(f"{k}: {v}" for k, v in counts.items()))
    elif kind == "monte_carlo":
        for r in summary["results"]:
            lines.append(f"  {r['model']:26s} {r['controller']:18s} pushes {r['pushes']}, "
                         f"agreement with theory {100 * r['agreement_with_theory']:.2f} %")
            for n, b in r["budgets"].items():
                lines.append(f"      N = {n}: P(success) crosses 0.5 at {b['crossing']:8.2f}, theory m w0 d_N = {b['threshold']:8.2f}")
    return "\n".join(lines)
