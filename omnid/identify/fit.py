"""The fit: bounded trust-region least squares on log-scaled parameters, batched Jacobians.

Method (measured in ``scripts/bench_identify.py``): a global stage evaluates the preset and
``samples`` Latin-hypercube candidates in the plausible box (preset / 3 .. preset * 3) as one
batch; the best ``starts`` of them start ``scipy.optimize.least_squares`` (``trf``) within the
bounds (the schema's range intersected with preset / 100 .. preset * 100). Every Jacobian is one
batch: the point and a forward step of :data:`STEP` (log units, 10 %) in each parameter.
Intervals: the central Jacobian at the best point, its columns low-passed over
:data:`SMOOTH_WINDOWS`, and the residual variance counted per autocorrelation time.
Stop rules: ``ftol = xtol = 1e-4`` relative, ``gtol = 1e-8``, at most ``max_evaluations`` model
evaluations per start; a later start is abandoned when after :data:`ABANDON_AFTER` of its
evaluations its cost is still :data:`ABANDON_FACTOR` times the best so far. The best point over
all evaluations is kept, so Ctrl+C returns it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from omnid.identify.keys import FitKey, apply_values, hint
from omnid.identify.replay import Replay
from omnid.identify.residuals import Signals
from omnid.physics.robot_params import RobotParams

#: forward-difference step in log units (a 10 % change: the model's own speed loop runs on a
#: quantised encoder, so a smaller step sees that chatter more than the parameter; measured: with
#: one wheel's resistance per key a 3 % step stalls the trust region at 10-20 % errors, 10 %
#: converges within 2 %)
STEP = 0.1
#: the step of the final central Jacobian (intervals, identifiability)
FINAL_STEP = 0.1
START_FACTOR = 3.0
#: a later start whose cost after this many of its evaluations (function and Jacobian calls)...
ABANDON_AFTER = 4
#: ...is still this many times the best cost so far is abandoned: it cannot reach the best basin
#: within its budget (measured on the 60 s benchmark log: the second start was at 333 times the
#: best after 5 evaluations and still at 39 times after all 22; abandoning it cut the fit from
#: 83 s to 56 s with the same result)
ABANDON_FACTOR = 10.0
#: relative 95 % interval above which a parameter is flagged unidentifiable
UNIDENTIFIABLE_REL_CI = 1.0
#: a parameter correlated with another beyond this is flagged: the log cannot tell them apart
MAX_CORRELATION = 0.95
#: a direction of J^T J this much weaker than the strongest one is singular
SINGULAR_RATIO = 1e-8
#: forward and backward differences of an identifiable parameter agree at least this well
#: (cosine): below it the column is the quantised speed loop's chatter, not the parameter
MIN_AGREEMENT = 0.5
#: the Jacobian's columns are low-passed over this many residual windows (10 ms each) before the
#: intervals and the agreement test: a parameter's effect on the window means is smooth, the
#: quantised speed loop's chatter in a finite difference is not, and left in it makes J^T J
#: larger than the data's real information (intervals too narrow, measured on planted logs)
SMOOTH_WINDOWS = 10
#: longest lag of the residuals' autocorrelation (windows of 10 ms: 2 s)
MAX_LAG_WINDOWS = 200
#: the smallest error told from noise, as a fraction of each signal's scale (its spread)
NOISE_FLOOR = 0.01


@dataclass
class Problem:
    """Logs, their replays and signals, the base parameters and the keys: the cost of x."""

    runs: list[tuple[Replay, Signals]]
    base: RobotParams
    keys: list[FitKey]
    progress: Callable[[str], None] | None = None
    evaluations: int = 0
    rows: int = 0
    seconds: float = 0.0
    best_x: NDArray[np.float64] | None = None
    best_cost: float = math.inf
    log: list[str] = field(default_factory=list)

    @property
    def block_sizes(self) -> list[int]:
        """Residuals of each block, in the order of a residual row."""
        return [b.starts.size for _rep, sig in self.runs for b in sig.blocks]

    @property
    def lower(self) -> NDArray[np.float64]:
        return np.log([k.lo / k.ref for k in self.keys])

    @property
    def upper(self) -> NDArray[np.float64]:
        return np.log([k.hi / k.ref for k in self.keys])

    def values(self, x: NDArray[np.float64]) -> dict[str, float]:
        """The parameter values of log-point ``x``."""
        return {k.key: float(k.ref * math.exp(v)) for k, v in zip(self.keys, x, strict=True)}

    def params(self, x: NDArray[np.float64]) -> RobotParams:
        """The robot of log-point ``x``."""
        return apply_values(self.base, self.values(x))

    def batch(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N, M) residuals of every row of ``X`` (N, P): all logs, one batch per log."""
        t = time.perf_counter()
        params = [self.params(x) for x in X]
        for p in params:
            p.validate()
        R = np.concatenate([sig.residuals(rep.run(params)) for rep, sig in self.runs], axis=1)
        self.seconds += time.perf_counter() - t
        self.evaluations += 1
        self.rows += len(params)
        costs = np.sum(R**2, axis=1)
        i = int(np.argmin(costs))
        if costs[i] < self.best_cost:
            self.best_cost, self.best_x = float(costs[i]), np.array(X[i], dtype=np.float64)
        return R

    def cost(self, x: NDArray[np.float64]) -> float:
        """Sum of squared normalised residuals at ``x``."""
        return float(np.sum(self.batch(np.atleast_2d(x)) ** 2))


@dataclass(frozen=True)
class FitResult:
    """The fit's outcome in log space and in values, with its uncertainty."""

    x: NDArray[np.float64]
    values: dict[str, float]
    cost: float
    start_cost: float
    jacobian: NDArray[np.float64]
    sigma_log: NDArray[np.float64]
    correlation: NDArray[np.float64]
    unidentifiable: dict[str, str]
    at_bound: tuple[str, ...]
    interrupted: bool
    evaluations: int
    rows: int
    seconds: float
    starts: int
    autocorrelation_windows: float = 1.0

    def interval(self, i: int) -> tuple[float, float]:
        """95 % interval of parameter ``i`` (log-normal from the Jacobian)."""
        v = list(self.values.values())[i]
        s = float(self.sigma_log[i])
        if not math.isfinite(s):
            return (0.0, math.inf)
        return (v * math.exp(-1.96 * s), v * math.exp(1.96 * s))


def autocorrelation_time(r: NDArray[np.float64], sizes: Sequence[int]) -> float:
    """Integrated autocorrelation time of the residuals (in windows), >= 1.

    tau = 1 + 2 sum_k rho_k over the lags before the autocorrelation first turns negative
    (the initial positive sequence), rho_k pooled over the blocks: the residuals carry about
    size / tau independent samples, since the model's error is smooth over a transient.
    """
    num = np.zeros(MAX_LAG_WINDOWS + 1)
    at = 0
    for size in sizes:
        part = r[at : at + size]
        at += size
        for k in range(min(MAX_LAG_WINDOWS, size - 1) + 1):
            num[k] += float(np.dot(part[k:], part[: size - k]))
    if num[0] <= 0:
        return 1.0
    rho = num / num[0]
    tau = 1.0
    for k in range(1, rho.size):
        if rho[k] <= 0:
            break
        tau += 2.0 * float(rho[k])
    return tau


def smooth_rows(a: NDArray[np.float64], sizes: Sequence[int]) -> NDArray[np.float64]:
    """(K, M) ``a`` with each block's stretch of columns (``sizes``) a moving mean over
    :data:`SMOOTH_WINDOWS`."""
    from scipy.ndimage import uniform_filter1d

    out = np.empty_like(a)
    at = 0
    for size in sizes:
        part = a[:, at : at + size]
        out[:, at : at + size] = uniform_filter1d(part, min(SMOOTH_WINDOWS, size), axis=1)
        at += size
    return out


class _Abandoned(Exception):
    """A later start stopped by the abandonment rule (its message says why)."""


class Fitter:
    """Global stage, trust-region starts, then the uncertainty at the best point."""

    def __init__(
        self,
        problem: Problem,
        samples: int = 8,
        starts: int = 2,
        max_evaluations: int = 12,
        seed: int = 0,
    ) -> None:
        self.problem = problem
        self.samples = samples
        self.starts = starts
        self.max_evaluations = max_evaluations
        self.seed = seed

    def _say(self, text: str) -> None:
        if self.problem.progress is not None:
            self.problem.progress(text)

    def candidates(self) -> NDArray[np.float64]:
        """The preset (row 0) and Latin-hypercube samples of the plausible box."""
        from scipy.stats import qmc

        p = self.problem
        n = len(p.keys)
        lo = np.maximum(p.lower, -math.log(START_FACTOR))
        hi = np.minimum(p.upper, math.log(START_FACTOR))
        rows = [np.zeros(n)]
        if self.samples > 0 and n > 0:
            unit = qmc.LatinHypercube(d=n, seed=self.seed).random(self.samples)
            rows += list(lo + unit * (hi - lo))
        return np.array(rows)

    def run(self) -> FitResult:
        """Fit; on KeyboardInterrupt the best point so far (flagged ``interrupted``)."""
        p = self.problem
        interrupted = False
        start_cost = math.inf
        starts_done = 0
        try:
            X = self.candidates()
            self._say(f"global stage: {len(X)} candidates in one batch")
            R = p.batch(X)
            costs = np.sum(R**2, axis=1)
            start_cost = float(costs[0])
            self._say(f"preset cost {start_cost:.4g}, best candidate {float(costs.min()):.4g}")
            order = [int(i) for i in np.argsort(costs)]
            picks = order[: self.starts] if p.keys else []
            if 0 not in picks and p.keys:
                picks = [0] + picks[: max(0, self.starts - 1)]
            lb, ub = p.lower, p.upper
            for s, i in enumerate(picks):
                try:
                    self._trust_region(
                        np.clip(X[i], lb + 1e-9, ub - 1e-9), f"{s + 1}/{len(picks)}", s > 0
                    )
                except _Abandoned as why:
                    self._say(str(why))
                starts_done += 1
        except KeyboardInterrupt:
            interrupted = True
            self._say("interrupted: keeping the best fit so far")
        if p.best_x is None:
            raise KeyboardInterrupt
        return self._result(p.best_x, start_cost, interrupted, starts_done)

    def _trust_region(self, x0: NDArray[np.float64], label: str, may_abandon: bool) -> None:
        """One bounded trust-region run from ``x0`` (log space); a later start (``may_abandon``)
        raises :class:`_Abandoned` by the stop rule of the module's docstring."""
        from scipy.optimize import least_squares

        p = self.problem
        cache: dict[bytes, NDArray[np.float64]] = {}
        first = p.evaluations

        def fun(x: NDArray[np.float64]) -> NDArray[np.float64]:
            r = p.batch(np.atleast_2d(x))[0]
            cache[x.tobytes()] = r
            cost = float(np.sum(r**2))
            self._say(
                f"start {label}, evaluation {p.evaluations}, "
                f"cost {cost:.4g} (best {p.best_cost:.4g})"
            )
            done = p.evaluations - first
            if may_abandon and done >= ABANDON_AFTER and cost > ABANDON_FACTOR * p.best_cost:
                raise _Abandoned(
                    f"start {label} abandoned after {done} evaluations: cost {cost:.4g} is over "
                    f"{ABANDON_FACTOR:g} times the best {p.best_cost:.4g}"
                )
            return r

        def jac(x: NDArray[np.float64]) -> NDArray[np.float64]:
            return self._jacobian(x, cache.get(x.tobytes()))

        least_squares(
            fun,
            x0,
            jac=jac,
            bounds=(p.lower, p.upper),
            method="trf",
            x_scale=1.0,
            ftol=1e-4,
            xtol=1e-4,
            gtol=1e-8,
            max_nfev=self.max_evaluations,
        )

    def _jacobian(
        self, x: NDArray[np.float64], r0: NDArray[np.float64] | None
    ) -> NDArray[np.float64]:
        p = self.problem
        n = x.size
        lb, ub = p.lower, p.upper
        steps = np.where(x + STEP <= ub, STEP, -STEP)
        steps = np.where((x + steps < lb), STEP, steps)
        X = [x + np.eye(n)[i] * steps[i] for i in range(n)]
        if r0 is None:
            X = [x, *X]
        R = p.batch(np.array(X))
        if r0 is None:
            r0, R = R[0], R[1:]
        return np.asarray(((R - r0) / steps[:, None]).T)

    def _central_jacobian(
        self, x: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Central-difference Jacobian, the agreement (cosine) of the forward and backward
        columns, and the residuals at ``x``: one batch of 2n + 1 rows."""
        p = self.problem
        n = x.size
        eye = np.eye(n) * FINAL_STEP
        R = p.batch(np.array([x, *(x + eye), *(x - eye)]))
        r0 = R[0]
        sizes = p.block_sizes
        fwd = smooth_rows((R[1 : n + 1] - r0) / FINAL_STEP, sizes)
        bwd = smooth_rows((r0 - R[n + 1 :]) / FINAL_STEP, sizes)
        norms = np.linalg.norm(fwd, axis=1) * np.linalg.norm(bwd, axis=1)
        agree = np.where(norms > 0, np.sum(fwd * bwd, axis=1) / np.where(norms > 0, norms, 1), 0)
        return np.asarray(((fwd + bwd) / 2).T), agree, r0

    def _result(
        self, x: NDArray[np.float64], start_cost: float, interrupted: bool, starts: int
    ) -> FitResult:
        p = self.problem
        n = x.size
        tau = 1.0
        agree = np.ones(n)
        cost = p.best_cost
        central = None
        if n and not interrupted:
            try:
                central = self._central_jacobian(x)
            except KeyboardInterrupt:  # Ctrl+C during the intervals: the fit without them
                interrupted = True
                self._say("interrupted: keeping the fit, without intervals")
        if central is not None:
            J, agree, r = central
            cost = float(np.dot(r, r))
            if r.size > 2 and np.any(r):
                tau = autocorrelation_time(r, p.block_sizes)
        else:
            J = np.zeros((0, n))
        m = J.shape[0]
        sigma = np.full(n, math.inf)
        corr = np.eye(n)
        flagged: dict[str, str] = {}
        if n and m > n:
            jtj = J.T @ J
            # residuals of neighbouring windows are correlated (the model's error is smooth):
            # the variance counts the effective samples, one per autocorrelation time
            # and an error under NOISE_FLOOR of every signal's scale cannot be told from noise
            blocks = sum(len(sig.blocks) for _rep, sig in p.runs)
            floor = NOISE_FLOOR**2 * blocks
            var = max(cost, floor) / max(1, m - n) * tau
            w, v = np.linalg.eigh(jtj)
            top = float(w.max()) if w.size else 0.0
            cov = var * np.linalg.pinv(jtj, rcond=SINGULAR_RATIO)
            sigma = np.sqrt(np.maximum(np.diag(cov), 0.0))
            d = np.where(sigma > 0, sigma, 1.0)
            corr = cov / np.outer(d, d)
            for j, wj in enumerate(w):
                if top <= 0 or wj <= SINGULAR_RATIO * top:
                    for q in np.flatnonzero(np.abs(v[:, j]) > 0.3):
                        sigma[q] = math.inf
            for i, k in enumerate(p.keys):
                rel = (
                    math.exp(1.96 * float(sigma[i])) - 1.0 if math.isfinite(sigma[i]) else math.inf
                )
                if agree[i] < MIN_AGREEMENT:
                    flagged[k.key] = (
                        f"its effect is below the model's own loop noise (forward and backward "
                        f"differences agree {agree[i]:.2f}); record "
                        f"{hint(k.key, 'motion that depends on it')}"
                    )
                    continue
                others = [
                    f"{p.keys[j].key} ({corr[i, j]:+.3f})"
                    for j in range(n)
                    if j != i and math.isfinite(corr[i, j]) and abs(corr[i, j]) > MAX_CORRELATION
                ]
                if rel > UNIDENTIFIABLE_REL_CI or others:
                    if not math.isfinite(sigma[i]):
                        why = "singular direction"
                    elif rel > UNIDENTIFIABLE_REL_CI:
                        why = f"95 % interval +-{rel * 100:.0f} %"
                    else:
                        why = "the log cannot tell it apart from others"
                    if others:
                        why += "; correlated with " + ", ".join(others)
                    flagged[k.key] = f"{why}; record {hint(k.key, 'more varied motion')}"
        elif n:
            for k in p.keys:
                flagged[k.key] = "no Jacobian (interrupted or too few samples)"
        lb, ub = p.lower, p.upper
        at_bound = tuple(
            k.key
            for k, xi, a, b in zip(p.keys, x, lb, ub, strict=True)
            if xi - a < 1e-3 or b - xi < 1e-3
        )
        return FitResult(
            x=x,
            values=p.values(x),
            cost=cost,
            start_cost=start_cost,
            jacobian=J,
            sigma_log=sigma,
            correlation=corr,
            unidentifiable=flagged,
            at_bound=at_bound,
            interrupted=interrupted,
            evaluations=p.evaluations,
            rows=p.rows,
            seconds=p.seconds,
            starts=starts,
            autocorrelation_windows=tau,
        )
