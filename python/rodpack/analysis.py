"""The fits and selections behind the paper's figures (python/tests/test_analysis.py checks each on
synthetic data with a known answer). Units as in the store: lengths in the small diameter, time in
`sqrt(m/k_n)`, stress in `k_n/d`.

The headline results of a job (modulus, crossover strain, displacements per strain) are computed by
the campaign (docs/observables.md) and read from the store; what is here is what the figures add:
the fit `g = a (z - z_0)` over packings, the collapse constant of `gamma_c = c mu`, the early-time
power law of the viscous stress, the last cycle of an oscillation and the estimate of `phi_J`.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np
import pandas as pd

# The paper's infinite friction (MODEL.md, "What the paper reports"): mu = 10; larger (inf) counts too.
INFINITE_FRICTION = 10.0
# The paper's crossover of the packing at alpha 40, phi 0.11: gamma_c = 0.05 mu.
PAPER_CROSSOVER_PER_MU = 0.05
# Viscous stress (Fig. 7): the early-time power law is fitted past the hump of the first collisions at
# t ~ 1, from a decade after it...
EARLY_TIME_START = 10.0
# ... while the elastic g_0 gamma (with g_0 known) is at most a tenth of the stress (a larger share
# steepens the fitted exponent: 0.20 instead of 0.13 at a third, 0.16 at a tenth, on the synthetic curve of
# python/tests/test_analysis.py) ...
VISCOUS_DOMINANCE = 10.0
# ... or, with no g_0, over one decade of time from the start.
EARLY_TIME_DECADES_WITHOUT_G0 = 1.0


@dataclasses.dataclass
class Line:
    """`y = slope x + intercept`, fitted by least squares to `points` points."""

    slope: float
    intercept: float
    points: int

    def __call__(self, x):
        return self.slope * np.asarray(x, dtype=float) + self.intercept


def line_fit(x, y) -> Line:
    """The least-squares line through the finite points; NaN slope with fewer than two distinct `x`."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(np.unique(x)) < 2:
        return Line(math.nan, math.nan, len(x))
    xm, ym = x.mean(), y.mean()
    slope = float(np.sum((x - xm) * (y - ym)) / np.sum((x - xm) ** 2))
    return Line(slope, float(ym - slope * xm), len(x))


@dataclasses.dataclass
class ZeroCrossing:
    """`g = slope (z - z_0)`: the paper's fit of the modulus against the contact number (Fig. 2)."""

    slope: float
    z0: float
    points: int


def zero_crossing_fit(z, g) -> ZeroCrossing:
    """The least-squares line `g = a z + b` written as `a (z - z_0)`, `z_0 = -b/a`; NaN with fewer than
    two distinct `z`."""
    fit = line_fit(z, g)
    z0 = -fit.intercept / fit.slope if fit.slope == fit.slope and fit.slope != 0 else math.nan
    return ZeroCrossing(fit.slope, z0, fit.points)


@dataclasses.dataclass
class PowerLaw:
    """`y = prefactor x^exponent`, fitted as a line in log-log over `points` points."""

    exponent: float
    prefactor: float
    points: int

    def __call__(self, x):
        return self.prefactor * np.asarray(x, dtype=float) ** self.exponent


def power_law_fit(x, y) -> PowerLaw:
    """Least squares of `log y = eps log x + log A` over the points with both positive and finite."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    fit = line_fit(np.log(x[ok]), np.log(y[ok]))
    return PowerLaw(fit.slope, math.exp(fit.intercept) if fit.intercept == fit.intercept else math.nan, fit.points)


def early_time_window(time, response, elastic: Optional[float] = None) -> np.ndarray:
    """Which samples of a viscous start-up `response(time)` (the stress over `gammadot c_t`, or the
    stress itself) are in its early-time regime: from `EARLY_TIME_START` (a decade past the hump at
    `t ~ 1`) while `response >= VISCOUS_DOMINANCE * elastic * time` (`elastic`: the late-time slope of
    the response against time, `g_0 / c_t` for `sigma/(gammadot c_t)`); with no `elastic`, over
    `EARLY_TIME_DECADES_WITHOUT_G0` decade of time from the start."""
    t, f = np.asarray(time, dtype=float), np.asarray(response, dtype=float)
    mask = np.isfinite(t) & np.isfinite(f) & (t >= EARLY_TIME_START) & (f > 0)
    if elastic is not None and elastic > 0:
        viscous = f >= VISCOUS_DOMINANCE * elastic * t
        # the regime ends at the first sample where the elastic part catches up
        ended = np.cumsum(mask & ~viscous) > 0
        return mask & viscous & ~ended
    return mask & (t <= EARLY_TIME_START * 10**EARLY_TIME_DECADES_WITHOUT_G0)


@dataclasses.dataclass
class Collapse:
    """`gamma_c = per_mu * mu` over `points` ramps; `spread`: the standard deviation of
    `log10(gamma_c / mu)` (0 for an exact collapse)."""

    per_mu: float
    spread: float
    points: int


def crossover_collapse(mu, crossover_strain) -> Collapse:
    """The constant of `gamma_c = c mu` from ramps at several finite `mu`: the geometric mean of
    `gamma_c / mu` (a fit of `log gamma_c = log mu + log c` with slope one)."""
    mu, gc = np.asarray(mu, dtype=float), np.asarray(crossover_strain, dtype=float)
    ok = np.isfinite(mu) & np.isfinite(gc) & (mu > 0) & (gc > 0)
    if not ok.any():
        return Collapse(math.nan, math.nan, 0)
    logs = np.log10(gc[ok] / mu[ok])
    return Collapse(float(10 ** logs.mean()), float(logs.std()), int(ok.sum()))


def collapse_model(strain_over_mu, g_inf: float, g_0: float, per_mu: float = PAPER_CROSSOVER_PER_MU):
    """The paper's model of `sigma/gamma` against `x = gamma/mu`: `g_inf` up to the crossover `x = c`,
    then `sigma = g_0 gamma + g_inf gamma_c`, i.e. `g_0 + g_inf c / x`."""
    x = np.asarray(strain_over_mu, dtype=float)
    return np.where(x < per_mu, g_inf, g_0 + g_inf * per_mu / np.where(x > 0, x, np.inf))


# A start-up's linear range ends where its secant has fallen this far below its small-strain value ...
LINEAR_DROP = 0.05
# ... the secants counted from this multiple of the first positive strain of its series: a relaxation's
# residual (a fixed FIRE tolerance) is a share of the first increments' load that falls as they grow, 15 %
# at the study's first increments from 1e-8 at tolerance 1e-8 and 1.5 % a decade later (campaign plan's note)
LINEAR_RESOLVED_AFTER = 10.0
# ... and read through a running median over this many secants either side (fewer at the ends), so that
# one noisy sample (a rearrangement inside an increment) sets neither the modulus nor the limit
LINEAR_SMOOTHING = 2


@dataclasses.dataclass
class LinearRange:
    """A start-up's small-strain modulus and the strain where its linear range ends (`linear_range`)."""

    modulus: float
    # the strain past the modulus' sample from which the secant stays below (1 - drop) modulus (between
    # samples, interpolated in log strain); NaN where the curve is linear to its end (below)
    limit: float
    # the first strain counted: a limit within a few times it is set by where the counting began
    resolved_from: float
    points: int


def _running_median(x: np.ndarray, half: int) -> np.ndarray:
    """The median over `half` values either side of each, fewer at the ends (symmetric: a monotone sequence
    is left as it is)."""
    n = len(x)
    return np.array([np.median(x[k - h : k + h + 1]) for k in range(n) for h in [min(half, k, n - 1 - k)]])


def linear_range(strain, stress, drop: float = LINEAR_DROP, resolved_after: float = LINEAR_RESOLVED_AFTER) -> LinearRange:
    """The modulus of a zero-rate start-up at its smallest strains and where it stops being linear, from
    the secant `(sigma_k - sigma_0) / (gamma_k - gamma_0)` over the first sample (a quasistatic run's series
    begins at its first increment), counted from `resolved_after` times the first positive strain on (the
    first increments carry a relaxation's residual) and smoothed by a running median
    (`LINEAR_SMOOTHING`). The modulus is the smoothed secant's largest value: a curve that only softens has
    it at its first counted sample, and one whose secants are pulled down by an unbalanced start rises to
    it. The limit is the strain after it from which the secant stays below `(1 - drop)` times it. A curve
    whose last secant is still within `2 drop` of the modulus has not softened past its noise: NaN (linear
    to its end). `points`: the secants counted. A ramp's first samples hold its start-up transient (the
    viscous stress as the rate sets in), which this does not take out: read ramps by their window instead.

    Near jamming this is not the modulus over a fixed window: a packing a little above jamming stays
    linear only up to a strain that shrinks with its pressure (docs/paper.md, "The crossover law"), and a
    window past that strain reads a softened curve."""
    g, s = np.asarray(strain, dtype=float), np.asarray(stress, dtype=float)
    ok = np.isfinite(g) & np.isfinite(s)
    g, s = g[ok], s[ok]
    nothing = LinearRange(math.nan, math.nan, math.nan, 0)
    if len(g) < 2:
        return nothing
    positive = g[g > 0]
    counted = g[1:] >= resolved_after * (positive[0] if len(positive) else math.inf)
    at = g[1:][counted]
    secant = _running_median(((s[1:] - s[0]) / (g[1:] - g[0]))[counted], LINEAR_SMOOTHING)
    if len(secant) < 3:
        return dataclasses.replace(nothing, points=len(secant))
    top = int(np.argmax(secant))
    modulus = float(secant[top])
    if not modulus > 0:
        return LinearRange(math.nan, math.nan, float(at[0]), len(secant))
    floor = (1.0 - drop) * modulus
    last = top + int(np.nonzero(secant[top:] >= floor)[0][-1])
    if last + 1 == len(secant) or secant[-1] > (1.0 - 2.0 * drop) * modulus:
        return LinearRange(modulus, math.nan, float(at[0]), len(secant))
    # between the last sample above the floor and the next, in log strain (both strains are positive)
    (g0, g1), (s0, s1) = at[last : last + 2], secant[last : last + 2]
    t = (s0 - floor) / (s0 - s1)
    return LinearRange(modulus, float(g0 * (g1 / g0) ** t), float(at[0]), len(secant))


# A frictional curve resolves its onset of sliding where its small-strain modulus is within this share of
# its packing's infinite-friction one (below: it slid before its counted samples; above: its relaxations
# stopped short, as increments below FIRE's tolerance do) ...
ONSET_MODULUS_MATCH = 0.1
# ... the onset lies below this share of the strain where the infinite-friction curve itself softens
# (past it the network's own softening bends the curve, not the sliding) ...
ONSET_BELOW_NETWORK = 1.0 / 3.0
# ... and at least this many times its first counted strain: a curve that softens from its first counted
# samples on has a limit near `resolved_from / (1 - LINEAR_DROP)` whatever its onset, and at five times it
# the counting's start moves the limit by a fifth at most
ONSET_RESOLVED = 5.0


def sliding_onset(curve: LinearRange, infinite: LinearRange) -> float:
    """The strain where a frictional start-up begins to slide: where it stops being linear (`curve`), read
    against the same packing's infinite-friction start-up (`infinite`); NaN where the curve does not resolve
    it (`ONSET_MODULUS_MATCH`, `ONSET_BELOW_NETWORK`, `ONSET_RESOLVED`). An infinite-friction curve linear
    to its end (no limit) bounds nothing."""
    if not (infinite.modulus > 0 and abs(curve.modulus / infinite.modulus - 1.0) <= ONSET_MODULUS_MATCH):
        return math.nan
    if infinite.limit == infinite.limit and not curve.limit < ONSET_BELOW_NETWORK * infinite.limit:
        return math.nan
    if not curve.limit >= ONSET_RESOLVED * curve.resolved_from:
        return math.nan
    return curve.limit


def last_cycle(time, period: float, cycles: int) -> np.ndarray:
    """The samples of an oscillation (`gamma_0 sin(omega t)`, `cycles` periods from `t = 0`) in its last
    period, `t >= (cycles - 1) period`: the sample at the start of the cycle is included, so the loop
    closes."""
    t = np.asarray(time, dtype=float)
    return t >= (cycles - 1) * period * (1 - 1e-9)


def oscillation_period(job) -> float:
    """`2 pi / omega`, `omega` as the oscillation recorded it: its result `omega` (the one it ran with, given
    or the default of `OscillateSpec::angular_frequency`, crates/protocols/src/oscillate.rs), which a jobs
    table names `result_omega` where `omega` is also a parameter; else the job's parameter `omega`, where
    it was given. `job`: a row of `Campaign.jobs` or a dict."""
    for name in ("result_omega", "omega"):
        omega = job.get(name)
        if omega is not None and omega == omega:
            return 2 * math.pi / float(omega)
    raise ValueError("the oscillation records no omega (a job file written before the result `omega`): run it again")


def jamming_estimate(packings: pd.DataFrame) -> pd.DataFrame:
    """The store's estimate of `phi_J` per `alpha` from finished packings (columns `alpha`, `phi`,
    `jammed`): `phi_J` the lowest `phi` of a jammed packing, `phi_below` the highest `phi` below it of a
    packing that is not (NaN where none: then `phi_J` is only an upper bound). The jamming point lies in
    `(phi_below, phi_J]`; a finer `phi` grid near it narrows the bracket."""
    rows = []
    for alpha, group in packings.groupby("alpha", sort=True):
        jammed = group[group["jammed"].astype(bool)]
        if jammed.empty:
            rows.append({"alpha": alpha, "phi_J": math.nan, "phi_below": float(group["phi"].max()), "packings": len(group)})
            continue
        phi_j = float(jammed["phi"].min())
        below = group[(~group["jammed"].astype(bool)) & (group["phi"] < phi_j)]
        rows.append({"alpha": alpha, "phi_J": phi_j, "phi_below": float(below["phi"].max()) if len(below) else math.nan, "packings": len(group)})
    return pd.DataFrame(rows, columns=["alpha", "phi_J", "phi_below", "packings"])


def recorded_start(series: pd.DataFrame, name: str, results: Optional[dict] = None):
    """The value of series `name` at the start of the run as the job recorded it, and where from: the
    series' first sample when it is at zero strain, else the result `initial_<name>`; `(NaN, "none")`
    when the job holds neither (then see `extrapolated_start`)."""
    strain = series["strain"].to_numpy(dtype=float)
    if len(strain) and strain[0] == 0.0:
        return float(series[name].iloc[0]), "first sample"
    key = f"initial_{name}"
    if results is not None and key in results and results[key] == results[key]:
        return float(results[key]), key
    return math.nan, "none"


def extrapolated_start(strain, values, points: int = 3) -> float:
    """The line through the first `points` samples at zero strain: the start value of a curve that is
    linear from its start (an elastic response), estimated when the store holds no sample of the start."""
    strain, values = np.asarray(strain, dtype=float)[:points], np.asarray(values, dtype=float)[:points]
    return float(line_fit(strain, values)(0.0)) if len(strain) >= 2 else math.nan
