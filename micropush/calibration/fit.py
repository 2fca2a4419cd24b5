"""The joint fit: the plant quantities that make the short rollouts of `Replay` land where the
recording says, found with CMA-ES; an interval for each from a bootstrap over windows; the pairs
the data cannot separate.

The bootstrap moves the optimum to each resample's to first order, theta_b = theta - H^-1 sum_i
(w_bi - 1) g_i (window i's loss gradient g_i, the total loss's Hessian H, by central differences
at the optimum). The loss is rough at small scales (a contact starts or ends between two
candidates), so the differences span `curvature_step` of each bound's width: measured closer, the
roughness reads as curvature and a quantity the data barely pin (the friction, from a minute of
excitation) gets an interval far too narrow, which a search per resample started at the optimum
also gets, since it stays in the optimum's dent.

Loss: the mean pseudo-Huber error (scale `delta`, px) of the predicted robot and cell positions
over every detected frame of every window, so a mistracked frame costs linearly, not
quadratically, less what the prediction's own scatter adds to it (`draws_correction`: a
prediction is the mean of a few rollouts with Brownian motion). The search runs in the unit cube
of the bounds (log-spaced for quantities that scale, linear otherwise). The integer latency is
enumerated: a short search at each candidate, then the full search at the best.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from cmaes import CMA

from micropush.calibration.rollouts import Replay
from micropush.schema.calibration import LOG_SCALE
from micropush.stats import percentile_interval


@dataclass(frozen=True)
class Search:
    """How hard the search looks (the calibration config's `search`).

    Attributes:
        delta: the pseudo-Huber scale (px).
        generations: CMA-ES generations of the full search; probe_generations at each latency candidate.
        sigma0: the initial step, a fraction of each bound's width.
        population: CMA-ES population (None: its default 4 + 3 ln n).
        tol: stop when the best loss improves by less than this (relative) over `patience` generations.
        bootstrap: resamples of the windows for the intervals.
        curvature_step: the bootstrap's finite-difference step, a fraction of each bound's width.
        seed: the search's and the bootstrap's seed.
    """

    delta: float = 1.0
    generations: int = 150
    probe_generations: int = 40
    sigma0: float = 0.25
    population: int | None = None
    tol: float = 1e-6
    patience: int = 20
    bootstrap: int = 200
    curvature_step: float = 0.1
    seed: int = 0


@dataclass
class Fit:
    """A fit's outcome: values (every FITTABLE quantity, fitted or held), the fitted names, the
    loss at the optimum, intervals {name: (lo, hi)}, the bootstrap draws and what was noticed."""

    values: dict[str, float]
    fitted: list[str]
    loss: float
    latency_losses: dict[int, float] = field(default_factory=dict)
    intervals: dict[str, tuple[float, float]] = field(default_factory=dict)
    draws: dict[str, list[float]] = field(default_factory=dict)
    correlated: list[tuple[str, str, float]] = field(default_factory=list)
    evaluations: int = 0


def pseudo_huber(e: np.ndarray, delta: float) -> np.ndarray:
    return delta * delta * (np.sqrt(1.0 + (e / delta) ** 2) - 1.0)


def draws_correction(e: np.ndarray, spread: np.ndarray, delta: float) -> np.ndarray:
    """What a prediction's own Monte-Carlo scatter adds to its expected pseudo-Huber loss, to second
    order: a quarter of the loss's Laplacian in the plane at the error `e` (px) times the variance of
    the prediction (`spread`, px^2 summed over x and y). Subtracted, the loss no longer rewards a
    plant for scattering its draws less: the friction, whose contact slips scatter the cell, was
    fitted high by it (eight 5-minute recordings of five plants, the loss against the friction alone:
    its minimum +0.029 above the truth on average without it, +0.011 with it)."""
    u = (e / delta) ** 2
    return 0.25 * ((1.0 + u) ** -1.5 + 1.0 / np.sqrt(1.0 + u)) * spread


class Objective:
    """Loss of candidate plants on the windows of a `Replay`, optionally weighted per window (a
    bootstrap resample is a weighting)."""

    def __init__(self, replay: Replay, held: dict[str, float], names: list[str], bounds: dict[str, tuple[float, float]],
                 delta: float):
        self.replay, self.held, self.names, self.bounds, self.delta = replay, held, names, bounds, delta
        self.evaluations = 0

    def to_values(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Unit-cube points (P, n) as plant quantities ((P,) arrays for every FITTABLE name)."""
        x = np.atleast_2d(x)
        out = {k: np.full(len(x), float(v)) for k, v in self.held.items()}
        for j, name in enumerate(self.names):
            lo, hi = self.bounds[name]
            out[name] = lo * (hi / lo) ** x[:, j] if name in LOG_SCALE else lo + (hi - lo) * x[:, j]
        # kinetic friction never exceeds static (the simulator's schema requires it)
        out["mu_kinetic"] = np.minimum(out["mu_kinetic"], out["mu_static"])
        return out

    def to_unit(self, values: dict[str, float]) -> np.ndarray:
        x = []
        for name in self.names:
            lo, hi = self.bounds[name]
            v = min(max(float(values[name]), lo), hi)
            x.append(math.log(v / lo) / math.log(hi / lo) if name in LOG_SCALE else (v - lo) / (hi - lo))
        return np.clip(np.asarray(x), 0.0, 1.0)

    def per_window(self, x: np.ndarray, latency: int) -> np.ndarray:
        """(P, W): each window's summed loss and its count of detected points, as loss/count pairs."""
        params = self.to_values(x)
        e, ok, spread = self.replay.errors_and_spread(params, latency)
        self.evaluations += len(np.atleast_2d(x))
        ok = np.broadcast_to(ok[None], e.shape)
        # a candidate whose rollout is not finite is the worst there is, never a good fit
        finite = np.isfinite(e) & np.isfinite(spread)
        e0 = np.where(finite, e, 0.0)
        loss = np.where(finite, pseudo_huber(e0, self.delta) - draws_correction(e0, np.where(finite, spread, 0.0), self.delta), 1e12)
        loss = np.where(ok, loss, 0.0)
        return loss.sum(axis=2), ok.sum(axis=2)

    def __call__(self, x: np.ndarray, latency: int, weights: np.ndarray | None = None) -> np.ndarray:
        s, n = self.per_window(x, latency)
        w = np.ones(s.shape[1]) if weights is None else weights
        return (s * w).sum(axis=1) / max(float((n * w).sum(axis=1).max()), 1.0)


def new_cma(x0: np.ndarray, sigma0: float, seed: int, population: int | None) -> CMA:
    return CMA(mean=x0.astype(float), sigma=float(sigma0), bounds=np.array([[0.0, 1.0]] * len(x0)), seed=int(seed),
               population_size=population)


def cma_run(obj: Objective, opt: CMA, latency: int, generations: int, best: tuple[np.ndarray, float],
            weights: np.ndarray | None = None, tol: float = 0.0, patience: int = 0) -> tuple[np.ndarray, float]:
    """Step a CMA-ES (in the unit cube) for up to `generations`, from the best point so far; stops
    early when the best loss has improved by at most `tol` (relative) over `patience` generations
    (patience 0: never) or CMA-ES says it has converged. Returns the best point and its loss."""
    best_x, best_loss = best
    history = [best_loss]
    for _ in range(generations):
        xs = np.array([opt.ask() for _ in range(opt.population_size)])
        losses = obj(xs, latency, weights)
        opt.tell(list(zip(xs, losses)))
        i = int(np.argmin(losses))
        if losses[i] < best_loss:
            best_loss, best_x = float(losses[i]), xs[i].copy()
        history.append(best_loss)
        if patience and len(history) > patience and history[-patience - 1] - best_loss <= tol * max(abs(best_loss), 1e-12):
            break
        if opt.should_stop():
            break
    return best_x, best_loss


def fit(replay: Replay, nominal: dict[str, float], names: list[str], bounds: dict[str, tuple[float, float]],
        search: Search, start: dict[str, float] | None = None) -> Fit:
    """Fit `names` (FITTABLE quantities; `latency_steps` enumerated over its integer bounds) from
    `start` (first guesses, else nominal), holding the rest at `nominal`; then the bootstrap."""
    start = {**nominal, **(start or {})}
    if "mu_kinetic" in names and "mu_static" not in names:
        # kinetic friction never exceeds static: with mu_static held, that is mu_kinetic's bound (a
        # clip instead would leave a flat region where the search can settle)
        lo, hi = bounds["mu_kinetic"]
        bounds = {**bounds, "mu_kinetic": (lo, min(hi, float(nominal["mu_static"])))}
    continuous = [n for n in names if n != "latency_steps"]
    held = {k: v for k, v in nominal.items() if k not in continuous and k != "latency_steps"}
    obj = Objective(replay, held, continuous, bounds, search.delta)
    x0 = obj.to_unit(start)
    if "latency_steps" in names:
        lo, hi = (int(round(b)) for b in bounds["latency_steps"])
        candidates = list(range(lo, hi + 1))
    else:
        candidates = [int(nominal["latency_steps"])]
    # a short search at each latency; the best one's search then goes on
    probes, opts = {}, {}
    for d in candidates:
        start_loss = float(obj(x0[None, :], d)[0])
        if not continuous:
            probes[d] = (x0, start_loss)
            continue
        opts[d] = new_cma(x0, search.sigma0, search.seed + d, search.population)
        probes[d] = cma_run(obj, opts[d], d, search.probe_generations if len(candidates) > 1 else 0, (x0, start_loss))
    latency = min(probes, key=lambda d: probes[d][1])
    x, loss = probes[latency]
    if continuous:
        x, loss = cma_run(obj, opts[latency], latency, search.generations, probes[latency], tol=search.tol,
                          patience=search.patience)
    values = {k: float(v[0]) for k, v in obj.to_values(x).items()}
    values["latency_steps"] = latency
    out = Fit(values=values, fitted=list(names), loss=loss, latency_losses={d: p[1] for d, p in probes.items()})

    # the bootstrap: windows resampled with replacement; the latency re-chosen from each candidate's
    # probe optimum under the resample's weights, the rest moved to the resample's optimum
    if search.bootstrap > 0 and len(replay.wins) > 1:
        rng = np.random.default_rng(np.random.SeedSequence([search.seed, 7919]))
        W = len(replay.wins)
        per = {d: obj.per_window(p[0][None, :], d)[0][0] for d, p in probes.items()} if len(candidates) > 1 else {}
        weights = np.stack([np.bincount(rng.integers(0, W, W), minlength=W).astype(float) for _ in range(search.bootstrap)])
        draws = {n: [] for n in names}
        lat = np.full(search.bootstrap, latency)
        if per:  # each resample's latency: the probe whose optimum fits its windows best
            lat = np.array(list(per))[np.argmin(np.stack([weights @ per[d] for d in per]), axis=0)]
            draws["latency_steps"] = [float(v) for v in lat]
        elif "latency_steps" in names:  # one candidate: it is the interval
            draws["latency_steps"] = [float(latency)] * search.bootstrap
        if continuous:
            # each resample's continuous values moved from the optimum at its own latency (the full
            # search's, or that latency's probe): an interval not conditional on one latency
            xb = np.empty((search.bootstrap, len(x)))
            for d in np.unique(lat):
                sel = lat == d
                xb[sel] = first_order_resamples(obj, x if d == latency else probes[int(d)][0], int(d), weights[sel],
                                                search.curvature_step)
            moved = obj.to_values(xb)
            for n in continuous:
                draws[n] = [float(v) for v in moved[n]]
        out.draws = draws
        out.intervals = {n: percentile_interval(v, integer=n == "latency_steps") for n, v in draws.items()}
        out.correlated = correlated_pairs(draws)
    out.evaluations = obj.evaluations
    return out


def first_order_resamples(obj: Objective, x: np.ndarray, latency: int, weights: np.ndarray, step: float) -> np.ndarray:
    """The optimum `x` (unit cube) moved to each resample's (rows of `weights`, window counts) to
    first order: x - H^-1 sum_i (w_i - 1) g_i, clipped to the bounds. A direction of no curvature
    (H's eigenvalue below 1e-9 of its largest) moves as far as the bounds allow."""
    n = len(x)
    xc = np.clip(x, step, 1.0 - step)  # the stencil inside the bounds
    E = np.eye(n) * step
    pts = [xc + E[j] for j in range(n)] + [xc - E[j] for j in range(n)]
    pts += [xc + si * E[i] + sj * E[j] for i in range(n) for j in range(n) for si in (1, -1) for sj in (1, -1)]
    s, _ = obj.per_window(np.array(pts), latency)
    g = (s[:n] - s[n:2 * n]) / (2 * step)  # (n, W)
    q = s[2 * n:].sum(axis=1).reshape(n, n, 2, 2)
    H = (q[:, :, 0, 0] - q[:, :, 0, 1] - q[:, :, 1, 0] + q[:, :, 1, 1]) / (4 * step * step)
    lam, V = np.linalg.eigh(0.5 * (H + H.T))
    lam = np.maximum(lam, 1e-9 * max(float(lam.max()), 1e-12))
    shift = (V / lam) @ V.T @ (g @ (weights - 1.0).T)  # (n, B)
    return np.clip(x[:, None] - shift, 0.0, 1.0).T


def correlated_pairs(draws: dict[str, list[float]], threshold: float = 0.9) -> list[tuple[str, str, float]]:
    """Fitted pairs whose bootstrap draws move together (|r| >= threshold): these recordings do not
    separate them, whatever their intervals say one by one."""
    names = [n for n, v in draws.items() if np.std(v) > 0]
    out = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            r = float(np.corrcoef(draws[a], draws[b])[0, 1])
            if abs(r) >= threshold:
                out.append((a, b, r))
    return out


def rms_error(replay: Replay, values: dict[str, float]) -> float:
    """Root-mean-square prediction error (px) of one plant over every detected point of every window."""
    params = {k: np.array([float(v)]) for k, v in values.items() if k != "latency_steps"}
    e, ok = replay.errors(params, int(values["latency_steps"]))
    return float(np.sqrt(np.mean(e[0][ok] ** 2)))
