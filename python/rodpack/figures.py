"""The paper's figures from whatever a store holds: `python -m rodpack.figures STORE [STORE ...] --out DIR`
(several stores are read as one: `rodpack.together`).

Each figure is drawn from the finished jobs it needs, as PNG and PDF, with the plotted data beside it
as CSV (`figN_<name>.{png,pdf,csv}`; fits as `figN_<name>_fit.csv`). A figure whose jobs are missing is
skipped with one line naming the campaign keys that would make it. The numbers the paper quotes
(`z_0`, `gamma_c / mu`, `eps`) are printed.

1. `g_inf` (`mu >= 10`: the zero-rate quasistatic start-up where there is one, else the ramp; over its
   window, and hollow at small strain, read off a zero-rate curve's series by `analysis.linear_range`)
   against `z`, per `alpha`, the packings of the frictional preparation's MD compression (a `compression_rate`;
   every `preparation_mu`, 0 included) apart from the paper's FIRE-prepared ones, with the latter's `g_0`
   (quasistatic, and ramps at `mu = 0`), the paper's `z_0` band (6 to 6.5) and the fit `g = a (z - z_0)`
   per alpha over the FIRE-prepared packings (the paper's) and over both preparations, each with the
   window's moduli and with the small-strain ones
2. `(delta_t/gamma)^2` against `z`, raw and over `l^2`; `(delta_n/gamma)^2` against `z`
3. the side-contact modulus `g_s` against `z`, with the full `g_inf` of the longest rods
4. `(delta_y/gamma)^2` against `z`, raw and over `l^2`
5. stress against strain for every `mu` of one packing, with the `g_inf gamma` and `g_0 gamma` lines;
   `sigma/gamma` against `gamma/mu` with `gamma/mu = 0.05` and the model `sigma = g_0 gamma + g_inf gamma_c`;
   the ramps and, where the store has them, the zero-rate (frictional quasistatic) start-ups
6. the strain cycle nearest `gamma_0 = 1e-4` (and `mu = 1e-5`): stress against strain over the last
   cycle, with the limits `g_inf gamma` and `g_0 gamma`; an oscillation's and, where the store has one on
   its packing at its amplitude and `mu` (or alone), the zero-rate loop of a quasistatic cycle
7. viscous dissipation at `mu = 0`: stress against strain for every `c_t/c_n` with the quasistatic line;
   `sigma/(gammadot c_t)` against `t/c_t` with the early-time power law `x^eps` and the elastic line
8. the estimate of `phi_J alpha` and the packings' `z` against `alpha` (the FIRE-prepared packings')
9. the crossover against the slip estimate `mu <f_n>/(k_t delta_t/gamma)` and what follows from it (plateau,
   large-strain slope, the cycle's `G''`, `g_inf/g_0` against pressure), and the onset of sliding (where a
   start-up stops being linear, read off its series) over the same estimate

Conventions: `z` is the packing's contact number (`packing_contact_number`: every rod counted); `l` is
the length of the small rods, `alpha` in units of the small diameter; stresses are changes from the start
of the run (`stress_change` says where the start value comes from); among jobs that differ only
in numerical settings the figure takes the most accurate (`pick_most_accurate`).
"""
from __future__ import annotations

import argparse
import dataclasses
import functools
import math
import pathlib
import sys
from typing import Callable, Dict, List, Optional

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from . import analysis
from .store import StoreError
from .analysis import INFINITE_FRICTION, PAPER_CROSSOVER_PER_MU

# the contact number of a shear job's packing (the store's `z`)
Z = "packing_contact_number"
# the paper's strain cycle (Fig. 6C)
PAPER_AMPLITUDE = 1e-4
PAPER_CYCLE_MU = 1e-5
# keys a campaign file needs for each kind of job the figures use (said when a figure is skipped)
KEYS_INFINITE = "law: {mu: [10]} with a ramp protocol (kind: ramp) over packings of several phi per alpha (packing: {alpha: [...], phi: [...]})"
KEYS_G0 = "a quasistatic protocol (kind: quasistatic, strain_step, final_strain) or law mu: 0 with a ramp"


class Missing(Exception):
    """The store holds none of the jobs a figure needs; the message names the campaign keys to add."""


@dataclasses.dataclass
class Drawn:
    """A figure, its data (`csv[""]` beside the figure, `csv["fit"]` as `<name>_fit.csv`) and the lines
    it prints (the fitted numbers)."""

    figure: "plt.Figure"
    csv: Dict[str, pd.DataFrame]
    lines: List[str]


# -- selections ------------------------------------------------------------------------------------
def done(jobs: pd.DataFrame, kind: str) -> pd.DataFrame:
    return jobs[(jobs["kind"] == kind) & (jobs["status"] == "done")]


def frictionless_quasistatic(jobs: pd.DataFrame) -> pd.DataFrame:
    """The done quasistatic jobs that are the frictionless reference: without a law of their own (no `mu`)
    or at `mu = 0`. A frictional quasistatic run is the zero-rate limit of a ramp at its `mu`, not `g_0`."""
    qs = done(jobs, "quasistatic")
    mu = column(qs, "mu")
    return qs[mu.isna() | (mu == 0)]


def frictional_quasistatic(jobs: pd.DataFrame) -> pd.DataFrame:
    """The done quasistatic jobs with a friction of their own (`mu > 0`): the zero-rate start-ups (and
    cycles) figures 5 and 6 draw beside the ramps and oscillations."""
    qs = done(jobs, "quasistatic")
    return qs[column(qs, "mu") > 0]


def start_up(strain: np.ndarray) -> slice:
    """The samples of a run's start-up: up to its first reversal (a quasistatic run with `cycles` goes on
    to the amplitude's negative and back), all of a ramp's."""
    falls = np.nonzero(np.diff(strain) < 0)[0]
    return slice(0, int(falls[0]) + 1 if len(falls) else len(strain))


def last_loop(strain: np.ndarray) -> np.ndarray:
    """Whether each sample of a quasistatic cycle run is on its last loop: from the last sample before it
    at `+gamma_0` (the reversal the loop starts from) to the end."""
    top = np.nonzero(np.isclose(strain, strain.max(), rtol=1e-9, atol=0))[0]
    start = top[-2] if len(top) >= 2 else 0
    return np.arange(len(strain)) >= start


def column(jobs: pd.DataFrame, name: str) -> pd.Series:
    """A column as floats (NaN where absent)."""
    if name not in jobs:
        return pd.Series(math.nan, index=jobs.index, dtype=float)
    return pd.to_numeric(jobs[name], errors="coerce").astype(float)


def pick_most_accurate(jobs: pd.DataFrame, by: List[str]) -> pd.DataFrame:
    """One job per value of `by`, in the order of the reference of `rodpack campaign report`
    (crates/campaign/src/report.rs, `fineness`; docs/accuracy.md): the smallest strain rate, then the
    smallest quasistatic increment (`strain_step`), then the smallest time step it ran with
    (`cost_time_step`), then the tightest FIRE tolerance (the job's own,
    else its packing's), then f64 before any other precision, a missing number counting as 0 as there;
    a tie goes to the first in the table (plan order, as the report's). Only then, between jobs the report
    never compares (it groups by every physical parameter), the larger final strain."""
    if jobs.empty:
        return jobs
    time_step = column(jobs, "cost_time_step")
    precision = jobs["precision"] if "precision" in jobs else pd.Series(None, index=jobs.index, dtype=object)
    keys = {
        "_rate": column(jobs, "strain_rate").fillna(0.0),
        "_step": column(jobs, "strain_step").fillna(0.0),
        "_dt": time_step.where(np.isfinite(time_step), 0.0),
        "_tolerance": column(jobs, "fire_tolerance").fillna(0.0),
        "_precision": (precision.notna() & (precision != "f64")).astype(float),
        "_final": -column(jobs, "final_strain").fillna(0.0),
        "_order": pd.Series(np.arange(len(jobs)), index=jobs.index),
    }
    keyed = jobs.assign(**keys).sort_values(list(keys))
    return keyed.drop_duplicates(subset=by, keep="first").drop(columns=list(keys)).sort_index()


def infinite_friction_ramps(jobs: pd.DataFrame) -> pd.DataFrame:
    """Finished ramps at the paper's infinite friction (`mu >= 10`, inf included), one per packing
    (`mu = 10` before larger ones)."""
    ramps = done(jobs, "ramp")
    ramps = ramps[column(ramps, "mu") >= INFINITE_FRICTION]
    ramps = ramps.assign(_mu=column(ramps, "mu")).sort_values("_mu", kind="stable").drop(columns="_mu")
    return pick_most_accurate(ramps, ["packing"])


def infinite_friction_moduli(jobs: pd.DataFrame) -> pd.DataFrame:
    """`g_inf` per packing: the zero-rate one (the most accurate frictional quasistatic start-up at
    `mu >= 10`) where the store has it, else the most accurate ramp's at `mu >= 10`. The rows are the
    jobs', with `source` (`quasistatic` or `ramp`) and `modulus` finite (figures 1 and 9)."""
    qs = done(jobs, "quasistatic")
    qs = qs[(column(qs, "mu") >= INFINITE_FRICTION) & np.isfinite(column(qs, "modulus"))]
    qs = pick_most_accurate(qs, ["packing"]).assign(source="quasistatic")
    ramps = infinite_friction_ramps(jobs)
    if not qs.empty and not ramps.empty:
        ramps = ramps[~ramps["packing"].isin(qs["packing"])]
    ramps = ramps[np.isfinite(column(ramps, "modulus"))].assign(source="ramp")
    return pd.concat([qs, ramps])


def preparation_mu(rows: pd.DataFrame) -> pd.Series:
    """The friction each row's packing was jammed with (its parameter `preparation_mu`, which a shear
    row carries under its own name; 0 where there is none)."""
    return column(rows, "preparation_mu").fillna(0.0)


def compressed(rows: pd.DataFrame) -> pd.Series:
    """Whether each row's packing was made by the frictional preparation's MD compression (it has a
    `compression_rate`; at `preparation_mu = 0` too, the protocol's own frictionless limit), not by the
    paper's frictionless preparation (FIRE from random centres)."""
    return np.isfinite(column(rows, "compression_rate"))


def frictionless_moduli(jobs: pd.DataFrame) -> pd.DataFrame:
    """`g_0` per packing where the store has one: the quasistatic modulus, else the modulus of a ramp at
    `mu = 0`. Columns `packing`, `alpha`, `phi`, `z`, `g_0`, `source`."""
    rows = []
    qs = frictionless_quasistatic(jobs)
    qs = qs[np.isfinite(column(qs, "modulus"))]
    qs = qs.assign(_step=column(qs, "strain_step")).sort_values("_step", kind="stable").drop_duplicates("packing")
    for _, r in qs.iterrows():
        rows.append({"packing": r["packing"], "alpha": r["alpha"], "phi": r["phi"], "z": r.get(Z, math.nan), "g_0": r["modulus"], "source": "quasistatic"})
    ramps = done(jobs, "ramp")
    ramps = pick_most_accurate(ramps[(column(ramps, "mu") == 0) & np.isfinite(column(ramps, "modulus"))], ["packing"])
    for _, r in ramps.iterrows():
        rows.append({"packing": r["packing"], "alpha": r["alpha"], "phi": r["phi"], "z": r.get(Z, math.nan), "g_0": r["modulus"], "source": "ramp mu = 0"})
    return pd.DataFrame(rows, columns=["packing", "alpha", "phi", "z", "g_0", "source"])


def modulus_of(table: pd.DataFrame, packing: str, name: str = "modulus") -> float:
    """The first finite `name` of `table`'s rows on `packing` (NaN if none)."""
    rows = table[table["packing"] == packing]
    values = column(rows, name).dropna()
    return float(values.iloc[0]) if len(values) else math.nan


def stress_change(campaign, row: pd.Series, name: str = "shear_stress"):
    """`(gamma, Delta sigma, where sigma(0) came from, the series)` of a shear job: its strain (the
    packing starts at zero) and series `name` less its value at the start of the run, as the job
    recorded it or, where it did not, as `packing_start` estimates it."""
    s = campaign.series(row["id"])
    results = {k: row[k] for k in row.index if k.startswith("initial_")}
    start, source = analysis.recorded_start(s, name, results)
    if source == "none":
        start, source = packing_start(campaign, row["packing"], name)
    return s["strain"].to_numpy(dtype=float), s[name].to_numpy(dtype=float) - start, source, s


@functools.lru_cache(maxsize=None)
def packing_start(campaign, packing: str, name: str):
    """`(value, source)` of series `name` at the start of any shear job on `packing`: every such job
    starts from the packing at rest, where the springs and dashpots carry nothing, so the value is the
    packing's. Estimated (`analysis.extrapolated_start`) from the job on it whose start is most nearly
    linear: a quasistatic run (no transient), else a ramp at infinite friction, else any ramp."""
    jobs = campaign.jobs
    on = jobs[(jobs["status"] == "done") & (jobs.get("packing") == packing)]
    ramps = on[on["kind"] == "ramp"]
    for candidates in (on[on["kind"] == "quasistatic"], ramps[column(ramps, "mu") >= INFINITE_FRICTION], ramps):
        for _, r in candidates.iterrows():
            s = campaign.series(r["id"])
            start, source = analysis.recorded_start(s, name)
            if source != "none":
                return start, f"{source} of {r['kind']} {r['id']}"
            value = analysis.extrapolated_start(s["strain"], s[name])
            if value == value:
                return value, "extrapolated"
    return math.nan, "none"


def alpha_colours(alphas) -> Dict[float, tuple]:
    alphas = sorted(set(alphas))
    cmap = plt.get_cmap("viridis")
    return {a: cmap(k / max(len(alphas) - 1, 1) * 0.9) for k, a in enumerate(alphas)}


def log_colour(values) -> Callable[[float], tuple]:
    """A colour per value on a log scale (for friction coefficients and rates)."""
    finite = [v for v in values if 0 < v < math.inf]
    lo, hi = (math.log10(min(finite)), math.log10(max(finite))) if finite else (0.0, 1.0)
    cmap = plt.get_cmap("plasma")
    return lambda v: cmap(0.85 * (math.log10(v) - lo) / (hi - lo) if hi > lo and 0 < v < math.inf else 0.0)


def positive(x, y):
    """The points a log-log plot can show."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    return x[ok], y[ok]


def mu_label(mu: float) -> str:
    return "mu = inf" if mu == math.inf else f"mu = {mu:g}"


# -- figures 1-4: a quantity of the mu = 10 ramps against z, per alpha ---------------------------------
def scatter_by_alpha(ax, rows: pd.DataFrame, values: pd.Series, colours, marker="o", filled=True, label="{alpha}") -> List[dict]:
    """One series per alpha of `values` against the packing's `z`; returns the CSV rows."""
    out = []
    for alpha, group in rows.groupby("alpha", sort=True):
        y = values.loc[group.index]
        ok = np.isfinite(y) & np.isfinite(column(group, Z))
        if not ok.any():
            continue
        c = colours[alpha]
        ax.plot(column(group, Z)[ok], y[ok], marker, color=c, mfc=c if filled else "none", ls="none", label=label.format(alpha=f"{alpha:g}"))
        for idx in group.index[ok]:
            out.append({"alpha": alpha, "phi": group.at[idx, "phi"], "seed": group.at[idx, "seed"] if "seed" in group else None, "packing": group.at[idx, "packing"], "z": group.at[idx, Z], "value": y[idx]})
    return out


def needs_results(ramps: pd.DataFrame, names: List[str], what: str) -> None:
    """Skip a figure whose mu = 10 ramps lack the results `names`."""
    if ramps.empty:
        raise Missing(f"needs ramps at mu = 10 on jammed packings: {KEYS_INFINITE}")
    lacking = [n for n in names if not np.isfinite(column(ramps, n)).any()]
    if lacking:
        raise Missing(
            f"the {len(ramps)} ramp(s) at mu = 10 have no {', '.join(lacking)} ({what}); stores written before the campaign had "
            "these results lack them, and a ramp too fast for the modulus window has none (see its warnings)"
        )


def fig_g_inf(campaign) -> Drawn:
    jobs = campaign.jobs
    ramps = infinite_friction_moduli(jobs)
    if ramps.empty:
        needs_results(infinite_friction_ramps(jobs), ["modulus"], "the modulus g_inf")
    prepared, by_md = preparation_mu(ramps), compressed(ramps)
    g0 = frictionless_moduli(jobs)
    # g_0 at the z of the paper's packings only: a compressed packing relaxed without its springs is another one
    g0 = g0[g0["packing"].isin(jobs.loc[(jobs["kind"] == "packing") & ~compressed(jobs), "id"])]
    colours = alpha_colours(list(ramps["alpha"]) + list(g0["alpha"]))
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5))
    # the paper's z_0 (6 to 6.5), an extrapolation from its frictionless packings
    ax.axvspan(6.0, 6.5, color="0.9", lw=0, label="paper's z_0")
    frictionless, frictional = ramps[~by_md], ramps[by_md]
    rows = [dict(r, quantity="g_inf") for r in scatter_by_alpha(ax, frictionless, column(frictionless, "modulus"), colours, label="g_inf, alpha {alpha}")]
    prepared_with = dict(zip(ramps["packing"], prepared))
    rows += [
        dict(r, quantity="g_inf (MD compression)", preparation_mu=prepared_with[r["packing"]])
        for r in scatter_by_alpha(ax, frictional, column(frictional, "modulus"), colours, "D", False, "g_inf, alpha {alpha}, MD compression (mu_prep >= 0)")
    ]
    scatter_by_alpha(bx, ramps, column(ramps, "modulus"), colours, label="g_inf, alpha {alpha}")
    for source, marker in (("quasistatic", "s"), ("ramp mu = 0", "^")):
        part = g0[g0["source"] == source].rename(columns={"z": Z})
        rows += [dict(r, quantity=f"g_0 ({source})") for r in scatter_by_alpha(bx, part, part["g_0"], colours, marker, False, f"g_0 {source}, alpha {{alpha}}")]
    # g_inf at small strain, read off each curve's series (analysis.linear_range): near jamming the default
    # window lies past the linear range (docs/paper.md, "The crossover law"); hollow, beside the window's
    small = small_strain_moduli(campaign, ramps)
    rows += [dict(r, quantity="g_inf (small strain)") for r in scatter_by_alpha(ax, ramps, small, colours, "o", False, "g_inf at small strain, alpha {alpha}")]
    fits, lines = [], []
    for alpha, group in ramps.groupby("alpha", sort=True):
        mine, md = prepared.loc[group.index], by_md.loc[group.index]
        # the paper's fit, over its frictionless preparation; and over every packing measured, both
        # preparations; each with the window's modulus and with the small-strain one
        for over, chosen, values, style in (
            ("frictionless", group[~md], column(group, "modulus"), "-"),
            ("both preparations", group, column(group, "modulus"), "--"),
            ("frictionless, small strain", group[~md], small.loc[group.index], ":"),
            ("both preparations, small strain", group, small.loc[group.index], "-."),
        ):
            measured = np.isfinite(values.loc[chosen.index])
            if over.startswith("both") and not (md & np.isfinite(values)).any():
                continue
            if over.endswith("small strain") and not measured.any():
                continue
            fit = analysis.zero_crossing_fit(column(chosen, Z), values.loc[chosen.index])
            fits.append({"alpha": alpha, "over": over, "z_0": fit.z0, "slope": fit.slope, "packings": fit.points})
            label = "" if over == "frictionless" else f", {over.removeprefix('frictionless, ')}"
            if fit.z0 == fit.z0:
                z = np.linspace(min(fit.z0, column(chosen, Z).min()), column(chosen, Z).max(), 50)
                ax.plot(z, fit.slope * (z - fit.z0), style, color=colours[alpha], lw=0.8)
                lines.append(f"alpha {alpha:g}{label}: z_0 = {fit.z0:.3f} (g = {fit.slope:.4g} (z - z_0), {fit.points} packings; paper: 6 to 6.5)")
            else:
                lines.append(f"alpha {alpha:g}{label}: no z_0 fit ({fit.points} packing(s): needs two of different z, i.e. several phi)")
        for mu_prep in sorted(set(mine[md])):
            z = column(group[md & (mine == mu_prep)], Z)
            lines.append(f"alpha {alpha:g}: MD compression at mu {mu_prep:g}: z {z.min():.3f} to {z.max():.3f} ({len(z)} packing(s))")
    ax.axhline(0, color="0.7", lw=0.5)
    ax.set_title("g_inf (mu = 10), fit g = a (z - z_0) per alpha")
    bx.set_yscale("log")
    bx.set_title("g_inf and the frictionless g_0")
    for a in (ax, bx):
        a.set_xlabel("z (packing)")
        a.set_ylabel("modulus")
        a.legend(fontsize=7)
    fig.tight_layout()
    return Drawn(fig, {"": pd.DataFrame(rows), "fit": pd.DataFrame(fits)}, lines)


def linear_range_of(campaign, row) -> analysis.LinearRange:
    """`analysis.linear_range` of a zero-rate start-up's stored series; NaN for a ramp (its first samples
    hold the start-up transient, which the secant from the first sample does not take out: a ramp is read
    over its window) and where the store holds no series for it."""
    if row["kind"] != "quasistatic":
        return analysis.LinearRange(math.nan, math.nan, math.nan, 0)
    try:
        series = campaign.series(row["id"])
    except (KeyError, StoreError):  # a synthetic campaign's, or a job file not there
        return analysis.LinearRange(math.nan, math.nan, math.nan, 0)
    return analysis.linear_range(series["strain"], series["shear_stress"])


def small_strain_moduli(campaign, rows: pd.DataFrame) -> pd.Series:
    """Each zero-rate row's modulus at small strain ([`linear_range_of`]; NaN for ramps)."""
    return pd.Series([linear_range_of(campaign, r).modulus for _, r in rows.iterrows()], index=rows.index, dtype=float)


def per_strain_squared(ramps: pd.DataFrame, name: str) -> pd.Series:
    return column(ramps, name) ** 2


def panels_against_z(ramps: pd.DataFrame, panels, title: str) -> Drawn:
    """One log panel per `(values, ylabel, quantity)` against the packings' z, a series per alpha; the CSV
    holds every point with its quantity."""
    colours = alpha_colours(ramps["alpha"])
    fig, axes = plt.subplots(1, len(panels), figsize=(4.3 * len(panels) + 0.5, 4.2))
    rows = []
    for ax, (values, ylabel, quantity) in zip(axes, panels):
        rows += [dict(r, quantity=quantity) for r in scatter_by_alpha(ax, ramps, values, colours, label="alpha {alpha}")]
        ax.set_yscale("log")
        ax.set_xlabel("z (packing)")
        ax.set_ylabel(ylabel)
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return Drawn(fig, {"": pd.DataFrame(rows)}, [])


def fig_displacements(campaign) -> Drawn:
    ramps = infinite_friction_ramps(campaign.jobs)
    needs_results(ramps, ["tangential_displacement_per_strain", "normal_overlap_change_per_strain"], "delta_t/gamma, delta_n/gamma")
    dt2 = per_strain_squared(ramps, "tangential_displacement_per_strain")
    panels = [
        (dt2, "(delta_t/gamma)^2", "delta_t_sq"),
        (dt2 / column(ramps, "alpha") ** 2, "(delta_t/gamma)^2 / l^2", "delta_t_sq_over_l_sq"),
        (per_strain_squared(ramps, "normal_overlap_change_per_strain"), "(delta_n/gamma)^2", "delta_n_sq"),
    ]
    return panels_against_z(ramps, panels, "spring and overlap growth per strain at mu = 10 (paper: delta_t ~ 0.1 gamma l, delta_n ~ d gamma)")


def fig_side_modulus(campaign) -> Drawn:
    ramps = infinite_friction_ramps(campaign.jobs)
    needs_results(ramps, ["side_contact_modulus"], "the side-contact modulus g_s")
    colours = alpha_colours(ramps["alpha"])
    fig, ax = plt.subplots(figsize=(6, 4.5))
    rows = [dict(r, quantity="g_s") for r in scatter_by_alpha(ax, ramps, column(ramps, "side_contact_modulus"), colours, label="g_s, alpha {alpha}")]
    longest = ramps[ramps["alpha"] == ramps["alpha"].max()]
    rows += [dict(r, quantity="g_inf") for r in scatter_by_alpha(ax, longest, column(longest, "modulus"), colours, "D", False, "g_inf, alpha {alpha}")]
    ax.set_yscale("log")
    ax.set_xlabel("z (packing)")
    ax.set_ylabel("modulus")
    ax.set_title("side-contact modulus g_s (mu = 10), full g_inf of the longest rods")
    ax.legend(fontsize=7)
    return Drawn(fig, {"": pd.DataFrame(rows)}, [])


def fig_nonaffine(campaign) -> Drawn:
    ramps = infinite_friction_ramps(campaign.jobs)
    needs_results(ramps, ["nonaffine_y_per_strain"], "delta_y/gamma")
    dy2 = per_strain_squared(ramps, "nonaffine_y_per_strain")
    panels = [(dy2, "(delta_y/gamma)^2", "delta_y_sq"), (dy2 / column(ramps, "alpha") ** 2, "(delta_y/gamma)^2 / l^2", "delta_y_sq_over_l_sq")]
    return panels_against_z(ramps, panels, "non-affine displacement along y per strain at mu = 10 (paper: delta_y ~ 0.05 gamma l)")


# -- figure 5: stress against strain over mu, and the collapse --------------------------------------
def busiest_packing(rows: pd.DataFrame, count: str) -> str:
    """The packing with the most distinct values of `count` among `rows` (then the longest rods, then
    plan order)."""
    stats = rows.groupby("packing", sort=False).agg(n=(count, "nunique"), alpha=("alpha", "max"))
    stats = stats.assign(order=range(len(stats))).sort_values(["n", "alpha", "order"], ascending=[False, False, True])
    return stats.index[0]


def fig_stress_strain(campaign) -> Drawn:
    jobs = campaign.jobs
    ramps, qs = done(jobs, "ramp"), frictional_quasistatic(jobs)
    if ramps.empty and qs.empty:
        raise Missing(
            "needs ramps over several mu on one packing: law: {mu: [1.0e-5, ..., 1, 10, 0]} with a ramp protocol, "
            "or their zero-rate limit: a quasistatic protocol with first_strain, strain_steps_per_decade and its own law"
        )
    packing = busiest_packing(pd.concat([ramps, qs]), "mu")
    ramps = pick_most_accurate(ramps[ramps["packing"] == packing], ["mu"])
    ramps = ramps.assign(_mu=column(ramps, "mu")).sort_values("_mu").drop(columns="_mu")
    # the zero-rate curves: one per mu, the finest increments first
    qs = qs[qs["packing"] == packing]
    qs = qs.assign(_mu=column(qs, "mu"), _step=column(qs, "strain_step")).sort_values(["_mu", "_step"], kind="stable")
    qs = qs.drop_duplicates("_mu").drop(columns=["_mu", "_step"])
    g0 = frictionless_moduli(jobs)
    g_inf = modulus_of(infinite_friction_ramps(jobs), packing)
    g_0 = modulus_of(g0, packing, "g_0")
    colour = log_colour(pd.concat([column(ramps, "mu"), column(qs, "mu")]))
    first = (ramps if len(ramps) else qs).iloc[0]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.6))
    rows, lines, sources = [], [], set()
    finite = []
    for protocol, runs in (("ramp", ramps), ("quasistatic", qs)):
        for _, r in runs.iterrows():
            mu = float(r["mu"])
            gamma, dsigma, source, _ = stress_change(campaign, r)
            upto = start_up(gamma)
            gamma, dsigma = gamma[upto], dsigma[upto]
            sources.add(source)
            style = {"color": "k", "lw": 2} if mu >= INFINITE_FRICTION else {"color": "0.5", "ls": "--", "lw": 2} if mu == 0 else {"color": colour(mu)}
            label = mu_label(mu)
            if protocol == "quasistatic":
                style, label = dict(style, ls="-.", marker=".", ms=3), f"{label}, zero rate"
            ax.loglog(*positive(gamma, dsigma), label=label, **style)
            rows += [{"protocol": protocol, "mu": mu, "strain": g, "shear_stress_change": s} for g, s in zip(gamma, dsigma)]
            if 0 < mu < INFINITE_FRICTION:
                finite.append(r)
                bx.loglog(*positive(gamma / mu, dsigma / gamma), label=label, **dict(style, color=colour(mu)))
    strains = [row["strain"] for row in rows if row["strain"] > 0]
    line = np.geomspace(min(strains, default=1e-6), max(strains, default=1.0), 20)
    if g_inf == g_inf:
        ax.loglog(line, g_inf * line, "k:", lw=1, label=f"g_inf gamma (g_inf = {g_inf:.3g})")
    if g_0 == g_0:
        ax.loglog(line, g_0 * line, ":", color="0.5", lw=1, label=f"g_0 gamma (g_0 = {g_0:.3g})")
    ax.set_xlabel("strain gamma")
    ax.set_ylabel("shear stress change")
    ax.set_title(f"packing {packing}: alpha {first['alpha']:g}, phi {first['phi']:g}")
    ax.legend(fontsize=7)
    fits = []
    if finite:
        finite = pd.DataFrame(finite)
        collapse = analysis.crossover_collapse(column(finite, "mu"), column(finite, "crossover_strain"))
        bx.axvline(PAPER_CROSSOVER_PER_MU, color="k", lw=0.8, ls="--", label="gamma/mu = 0.05 (paper)")
        if collapse.points:
            bx.axvline(collapse.per_mu, color="tab:red", lw=0.8, label=f"gamma_c/mu = {collapse.per_mu:.3g} (fit)")
            lines.append(
                f"gamma_c = {collapse.per_mu:.4g} mu over {collapse.points} ramp(s) and zero-rate curve(s) (spread {collapse.spread:.2g} in log10; paper: 0.05)"
            )
            fits.append({"packing": packing, "gamma_c_per_mu": collapse.per_mu, "log10_spread": collapse.spread, "ramps": collapse.points})
        else:
            lines.append("no crossover strain among the finite-mu curves (go further: their warnings say to which strain)")
        if g_inf == g_inf:
            lo, hi = bx.get_xlim()
            x = np.geomspace(lo, hi, 200)
            bx.loglog(x, analysis.collapse_model(x, g_inf, g_0 if g_0 == g_0 else 0.0), "k-", lw=1, label="model: sigma = g_0 gamma + g_inf gamma_c")
        bx.set_xlabel("gamma / mu")
        bx.set_ylabel("sigma / gamma")
        bx.legend(fontsize=7)
    else:
        bx.text(0.5, 0.5, "no finite mu > 0 on this packing", ha="center", transform=bx.transAxes)
    if "extrapolated" in sources:
        lines.append("sigma(0) extrapolated from the first samples of a quasistatic run or a ramp on the packing (the store holds no sample at zero strain)")
    fig.tight_layout()
    return Drawn(fig, {"": pd.DataFrame(rows), "fit": pd.DataFrame(fits)}, lines)


# -- figure 6: the strain cycle -----------------------------------------------------------------------
def log_distance(value: float, target: float) -> float:
    if not 0 < value < math.inf:
        return math.inf
    return abs(math.log10(value / target))


def closest_to_the_papers_cycle(runs: pd.DataFrame, amplitude_key: str) -> pd.DataFrame:
    """`runs` ordered by their distance to the paper's cycle (`gamma_0 = 1e-4`, `mu = 1e-5`), then by rate."""
    return runs.assign(
        _a=[log_distance(a, PAPER_AMPLITUDE) for a in column(runs, amplitude_key)],
        _m=[log_distance(m, PAPER_CYCLE_MU) for m in column(runs, "mu")],
        _rate=column(runs, "strain_rate"),
    ).sort_values(["_a", "_m", "_rate"], kind="stable")


def fig_cycle(campaign) -> Drawn:
    jobs = campaign.jobs
    osc = done(jobs, "oscillate")
    cycles = frictional_quasistatic(jobs)
    cycles = cycles[column(cycles, "cycles") > 0]
    if osc.empty and cycles.empty:
        raise Missing(
            "needs an oscillation: protocols: [{kind: oscillate, amplitude: 1.0e-4, strain_rate: ..., cycles: 3}] with law mu: 1.0e-5, "
            "or its zero-rate limit: {kind: quasistatic, final_strain: 1.0e-4, cycles: 2, first_strain: ..., strain_steps_per_decade: ..., law: {mu: 1.0e-5}}"
        )
    fig, ax = plt.subplots(figsize=(6, 4.5))
    lines, data, sources = [], [], set()
    r = None
    if len(osc):
        r = closest_to_the_papers_cycle(osc, "amplitude").iloc[0]
        gamma, dsigma, source, s = stress_change(campaign, r)
        sources.add(source)
        strain = s["strain"].to_numpy(dtype=float)
        try:
            period = analysis.oscillation_period(r)
        except ValueError as why:
            raise Missing(f"oscillation {r['id']}: {why}") from None
        last = analysis.last_cycle(s["time"], period, int(r["cycles"]))
        ax.plot(strain, dsigma, color="0.8", lw=0.8, label="all cycles")
        ax.plot(strain[last], dsigma[last], "o-", color="tab:blue", ms=3, label="last cycle")
        amplitude = float(r["amplitude"])
        data.append(pd.DataFrame({"protocol": "oscillate", "time": s["time"], "strain": strain, "shear_stress_change": dsigma, "last_cycle": last}))
    # the zero-rate loop: on the oscillation's packing at its amplitude and mu, or the one closest to the paper's
    if r is not None:
        same = cycles[(cycles["packing"] == r["packing"]) & np.isclose(column(cycles, "final_strain"), float(r["amplitude"])) & (column(cycles, "mu") == float(r["mu"]))]
    else:
        same = closest_to_the_papers_cycle(cycles, "final_strain").iloc[:1]
    if len(same):
        q = same.iloc[0]
        gamma, dsigma, source, _ = stress_change(campaign, q)
        sources.add(source)
        last = last_loop(gamma)
        ax.plot(gamma[last], dsigma[last], "s-", color="tab:red", ms=2, lw=1, label="last cycle, zero rate (quasistatic)")
        data.append(pd.DataFrame({"protocol": "quasistatic", "time": np.nan, "strain": gamma, "shear_stress_change": dsigma, "last_cycle": last}))
        if r is None:
            r, amplitude = q, float(q["final_strain"])
    elif r is not None and len(cycles):
        lines.append(f"no zero-rate loop drawn: no quasistatic cycle on packing {r['packing']} at amplitude {r['amplitude']:g} and {mu_label(float(r['mu']))}")
    line = np.linspace(-amplitude, amplitude, 2)
    g_inf = modulus_of(infinite_friction_ramps(jobs), r["packing"])
    g_0 = modulus_of(frictionless_moduli(jobs), r["packing"], "g_0")
    for g, style, name in ((g_inf, "k--", "g_inf gamma (mu = 10)"), (g_0, "k:", "g_0 gamma (mu = 0)")):
        if g == g:
            ax.plot(line, g * line, style, lw=1, label=f"{name}, {g:.3g}")
        else:
            lines.append(f"limit {name} not drawn: no such modulus on packing {r['packing']} ({KEYS_INFINITE if 'inf' in name else KEYS_G0})")
    if "extrapolated" in sources:
        lines.append("sigma(0) extrapolated from the first samples of a quasistatic run or a ramp on the packing (the store holds no sample at zero strain)")
    ax.set_xlabel("strain gamma")
    ax.set_ylabel("shear stress change")
    ax.ticklabel_format(style="sci", scilimits=(-2, 2))
    ax.set_title(f"cycle at gamma_0 = {amplitude:g}, {mu_label(float(r['mu']))}, alpha {r['alpha']:g}, phi {r['phi']:g}")
    ax.legend(fontsize=7)
    return Drawn(fig, {"": pd.concat(data, ignore_index=True)}, lines)


# -- figure 7: viscous dissipation at mu = 0 -----------------------------------------------------------
def fig_viscous(campaign) -> Drawn:
    jobs = campaign.jobs
    ramps = done(jobs, "ramp")
    ramps = ramps[column(ramps, "mu") == 0]
    if ramps.empty:
        raise Missing("needs ramps at mu = 0: law: {mu: [0], c_t: [0.05, ..., 2.0]} with a ramp protocol over strain_rate: [1.0e-6, 1.0e-7, 1.0e-8]")
    packing = busiest_packing(ramps.assign(_ct_rate=list(zip(column(ramps, "c_t"), column(ramps, "strain_rate")))), "_ct_rate")
    ramps = pick_most_accurate(ramps[ramps["packing"] == packing], ["c_t", "strain_rate"])
    rates = ramps.groupby("strain_rate")["c_t"].nunique().sort_index()
    rate = rates.index[rates.argmax()]
    qs = frictionless_quasistatic(jobs)
    qs = qs[qs["packing"] == packing]
    g_0 = modulus_of(frictionless_moduli(jobs[jobs["kind"] == "quasistatic"]), packing, "g_0")
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.6))
    ct_colour = log_colour(column(ramps, "c_t"))
    markers = dict(zip(sorted(column(ramps, "strain_rate").unique()), "o^sDv<>"))
    rows, fits, lines = [], [], []
    pooled_x, pooled_y = [], []
    for _, r in ramps.sort_values(["strain_rate", "c_t"]).iterrows():
        c_t, gdot, c_n = float(r["c_t"]), float(r["strain_rate"]), float(r.get("c_n", math.nan))
        gamma, dsigma, source, s = stress_change(campaign, r)
        time = s["time"].to_numpy(dtype=float)
        label = f"c_t/c_n = {c_t / c_n:g}, rate {gdot:g}"
        if gdot == rate:
            ax.loglog(*positive(gamma, dsigma), color=ct_colour(c_t), label=f"c_t/c_n = {c_t / c_n:g}")
        x, f = time / c_t, dsigma / (gdot * c_t)
        bx.loglog(*positive(x, f), marker=markers[gdot], ms=2.5, lw=0.6, color=ct_colour(c_t), label=label)
        window = analysis.early_time_window(time, f, g_0 / c_t if g_0 == g_0 else None)
        fit = analysis.power_law_fit(x[window], f[window])
        pooled_x += list(x[window])
        pooled_y += list(f[window])
        fits.append({"c_t": c_t, "strain_rate": gdot, "eps": fit.exponent, "prefactor": fit.prefactor, "points": fit.points})
        lines.append(f"{label}: eps = {fit.exponent:.3f} over {fit.points} early samples" if fit.points >= 3 else f"{label}: no early-time fit ({fit.points} samples with t >= {analysis.EARLY_TIME_START:g} in the viscous regime)")
        rows += [{"c_t": c_t, "c_n": c_n, "strain_rate": gdot, "time": t, "strain": g, "shear_stress_change": ds, "t_over_c_t": xx, "F": ff, "early": w} for t, g, ds, xx, ff, w in zip(time, gamma, dsigma, x, f, window)]
    if not qs.empty:
        q = qs.iloc[0]
        qg, qd, _, _ = stress_change(campaign, q)
        ax.loglog(*positive(qg, qd), "k-", lw=2, label="quasistatic")
    elif g_0 == g_0:
        gm = np.geomspace(1e-6, 1e-2, 10)
        ax.loglog(gm, g_0 * gm, "k-", lw=1, label="g_0 gamma")
    else:
        lines.append(f"no quasistatic line: no quasistatic job on packing {packing} ({KEYS_G0})")
    pooled = analysis.power_law_fit(pooled_x, pooled_y)
    if pooled.points >= 3:
        xs = np.geomspace(min(pooled_x), max(pooled_x), 20)
        bx.loglog(xs, pooled(xs), "r-", lw=2, label=f"x^eps, eps = {pooled.exponent:.3f}")
        lines.append(f"all curves: eps = {pooled.exponent:.3f} over {pooled.points} samples (paper: about 0.13)")
    lo, hi = bx.get_xlim()
    xs = np.geomspace(lo, hi, 20)
    if g_0 == g_0:
        bx.loglog(xs, g_0 * xs, "k--", lw=1, label="g_0 x (quasistatic)")
    else:
        bx.loglog(xs, xs * pooled_y[-1] / pooled_x[-1] if pooled_x else xs, "k--", lw=1, label="~ x")
    first = ramps.iloc[0]
    ax.set_title(f"mu = 0, rate {rate:g}: alpha {first['alpha']:g}, phi {first['phi']:g}")
    ax.set_xlabel("strain gamma")
    ax.set_ylabel("shear stress change")
    ax.legend(fontsize=7)
    bx.set_xlabel("t / c_t")
    bx.set_ylabel("sigma / (gammadot c_t)")
    bx.legend(fontsize=6)
    fig.tight_layout()
    return Drawn(fig, {"": pd.DataFrame(rows), "fit": pd.DataFrame(fits)}, lines)


# -- figure 8: the packings ------------------------------------------------------------------------------
def fig_packings(campaign) -> Drawn:
    packings = done(campaign.jobs, "packing")
    # the paper's jamming point and z_c = 8 + 2f are its frictionless preparation's
    packings = packings[~compressed(packings)]
    if packings.empty:
        raise Missing("needs packings of the frictionless preparation: packing: {n: ..., alpha: [...], phi: [...], seed: ...}")
    jam = analysis.jamming_estimate(packings)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    est = jam[np.isfinite(jam["phi_J"])]
    below = est["phi_below"].fillna(est["phi_J"])
    ax.errorbar(est["alpha"], est["phi_J"] * est["alpha"], yerr=[(est["phi_J"] - below) * est["alpha"], 0 * est["alpha"]], fmt="o", capsize=3)
    ax.set_xscale("log")
    ax.set_xlabel("alpha")
    ax.set_ylabel("phi_J alpha (estimate)")
    ax.set_title("phi_J: lowest jammed phi, bar down to the highest unjammed")
    jammed = packings[packings["jammed"].astype(bool)]
    sc = bx.scatter(jammed["alpha"], jammed["contact_number"], c=jammed["phi"], cmap="viridis")
    fig.colorbar(sc, ax=bx, label="phi")
    bx.set_xscale("log")
    bx.set_xlabel("alpha")
    bx.set_ylabel("z (jammed packings)")
    fig.tight_layout()
    lines = [
        f"alpha {a:g}: phi_J in ({b:g}, {p:g}], phi_J alpha <= {p * a:.3g}" if b == b else f"alpha {a:g}: phi_J <= {p:g} (no unjammed packing below it), phi_J alpha <= {p * a:.3g}"
        for a, p, b in zip(est["alpha"], est["phi_J"], est["phi_below"])
    ]
    lines += [f"alpha {a:g}: no jammed packing (highest phi {b:g})" for a, b in zip(jam["alpha"], jam["phi_below"]) if a not in set(est["alpha"])]
    # the paper's z_c = 8 + 2 f, f the rods with one of their own caps in a contact
    f = column(jammed, "one_cap_rod_fraction")
    if f.notna().any():
        z_c = 8 + 2 * f
        bx.scatter(jammed["alpha"], z_c, marker="_", s=200, color="k", label="8 + 2 f (paper's z_c)")
        bx.legend()
        excess = (column(jammed, "contact_number") - z_c)[f.notna()]
        lines.append(f"z - (8 + 2 f) over {int(f.notna().sum())} jammed packing(s): mean {excess.mean():.3g}, from {excess.min():.3g} to {excess.max():.3g}")
    cols = ["id", "alpha", "phi", "n", "seed", "jammed", "contact_number", "contact_number_without_rattlers", "pressure",
            "one_cap_rod_fraction", "both_caps_rod_fraction", "mean_normal_force"]
    return Drawn(fig, {"": packings[[c for c in cols if c in packings]], "fit": jam}, lines)


# -- figure 9: the crossover law -------------------------------------------------------------------------
def frictional_curves(jobs: pd.DataFrame) -> pd.DataFrame:
    """Finished start-ups (ramps and quasistatic runs) at finite `mu > 0` with a crossover."""
    rows = pd.concat([done(jobs, "ramp"), done(jobs, "quasistatic")])
    mu = column(rows, "mu")
    return rows[(mu > 0) & (mu < INFINITE_FRICTION) & np.isfinite(column(rows, "crossover_strain"))]


def log_where_positive(ax, x, y) -> None:
    """Log axes for a panel whose data have positive finite values on both (linear otherwise: an empty
    panel cannot be log-scaled)."""
    if positive(x, y)[0].size:
        ax.set(xscale="log", yscale="log")


def fig_crossover_law(campaign) -> Drawn:
    """gamma_c/mu against <f_n>/(k_t delta_t/gamma) (the estimate: a contact slides when k_t delta_t reaches
    mu <f_n>), sigma_y against g gamma_c, g_0 of the large-strain line against the frictionless g_0, the
    cycle's G'' against the Coulomb estimate, g_inf/g_0 against the pressure, and the onset of sliding
    (where a start-up stops being linear) over the estimate against mu."""
    jobs = campaign.jobs
    curves = frictional_curves(jobs)
    if curves.empty:
        raise Missing("needs frictional start-ups that reach 6 crossover strains: kind: quasistatic (or ramp), law: {mu: [...]}, final_strain")
    if not np.isfinite(column(curves, "crossover_strain_scaled")).any():
        raise Missing(f"the {len(curves)} curve(s) with a crossover have no crossover_strain_scaled: stores written before the results held the start's forces lack it")
    mu = column(curves, "mu")
    gamma_c = column(curves, "crossover_strain")
    # the store's gamma_c k_t (delta_t/gamma) / (mu <f_n>), so the force scale <f_n>/(k_t delta_t/gamma) is
    # gamma_c/mu over it, with the law's k_t and the curve's own delta_t/gamma (docs/observables.md)
    scale = (gamma_c / mu) / column(curves, "crossover_strain_scaled")
    table = pd.DataFrame({
        "id": curves["id"], "packing": curves["packing"], "kind": curves["kind"], "alpha": curves["alpha"], "mu": mu,
        "crossover_per_mu": gamma_c / mu, "force_scale": scale, "plateau_stress": column(curves, "plateau_stress"),
        "g_gamma_c": column(curves, "modulus") * gamma_c, "large_strain_modulus": column(curves, "large_strain_modulus"),
        "packing_pressure": column(curves, "packing_pressure"),
    })
    g0 = frictionless_moduli(jobs).drop_duplicates("packing").set_index("packing")["g_0"]
    table["g_0"] = table["packing"].map(g0).astype(float)
    fig, axes = plt.subplots(2, 3, figsize=(14, 8))
    # every alpha of the store's packings, so that a panel's alpha without frictional curves has its colour
    colours = alpha_colours(sorted(set(table["alpha"]) | set(column(done(jobs, "packing"), "alpha").dropna())))
    ok = np.isfinite(table["crossover_per_mu"]) & np.isfinite(table["force_scale"]) & (table["force_scale"] > 0)
    ratio = (table["crossover_per_mu"] / table["force_scale"])[ok]
    lines = []
    if ok.any():
        geo = float(np.exp(np.log(ratio).mean()))
        spread = float(np.exp(np.log(ratio).std()))
        lines.append(f"gamma_c/mu = {geo:.3g} <f_n>/(k_t delta_t/gamma) over {int(ok.sum())} curve(s) (geometric scatter x{spread:.3g}; "
                     f"from {ratio.min():.3g} to {ratio.max():.3g}); the paper's 0.05 mu is a ratio of {0.05 / table.loc[ok, 'force_scale'].median():.3g} at the median force scale")
    ax = axes[0, 0]
    for alpha, rows in table[ok].groupby("alpha"):
        ax.scatter(rows["force_scale"], rows["crossover_per_mu"], color=colours[alpha], label=f"alpha {alpha:g}")
    if ok.any():
        x = np.geomspace(table.loc[ok, "force_scale"].min(), table.loc[ok, "force_scale"].max(), 20)
        ax.plot(x, x, "k--", lw=1, label="gamma_c/mu = <f_n>/(k_t delta_t/gamma)")
    ax.axhline(0.05, color="grey", lw=1, ls=":", label="paper: 0.05")
    log_where_positive(ax, table.loc[ok, "force_scale"], table.loc[ok, "crossover_per_mu"])
    ax.set(xlabel="<f_n> / (k_t delta_t/gamma)", ylabel="gamma_c / mu", title="the crossover against its estimate")
    ax.legend(fontsize=7)
    ax = axes[0, 1]
    for alpha, rows in table.groupby("alpha"):
        ax.scatter(rows["g_gamma_c"], rows["plateau_stress"], color=colours[alpha], label=f"alpha {alpha:g}")
    log_where_positive(ax, table["g_gamma_c"], table["plateau_stress"])
    ax.set(xlabel="g gamma_c", ylabel="sigma_y", title="plateau stress against g gamma_c")
    ax = axes[0, 2]
    for alpha, rows in table.groupby("alpha"):
        ax.scatter(rows["g_0"], rows["large_strain_modulus"], color=colours[alpha], label=f"alpha {alpha:g}")
    log_where_positive(ax, table["g_0"], table["large_strain_modulus"])
    ax.set(xlabel="g_0 (frictionless quasistatic)", ylabel="large-strain modulus", title="large-strain slope against g_0")
    # the cycle: an elastic-plastic contact population (elastic g_inf - g_0 up to gamma_c, then sliding)
    # beside the g_0 network dissipates 4 (g_inf - g_0) gamma_c (gamma_0 - gamma_c) per cycle and volume
    ax = axes[1, 0]
    cycles = pd.concat([done(jobs, "quasistatic"), done(jobs, "oscillate")])
    cycles = cycles[np.isfinite(column(cycles, "loss_modulus")) & (column(cycles, "mu") > 0) & (column(cycles, "mu") < INFINITE_FRICTION)]
    g_inf = infinite_friction_moduli(jobs).set_index("packing")["modulus"]
    cycle_rows = []
    # an oscillation's amplitude, a quasistatic cycle's final strain (its rows have no amplitude: NaN)
    amplitudes = column(cycles, "amplitude").fillna(column(cycles, "final_strain"))
    for (_, r), a in zip(cycles.iterrows(), amplitudes):
        gi, g_0 = float(g_inf.get(r["packing"], math.nan)), float(g0.get(r["packing"], math.nan))
        same = table[(table["packing"] == r["packing"]) & np.isclose(table["mu"], float(r["mu"]))]
        gc = float(same["crossover_per_mu"].iloc[0] * r["mu"]) if len(same) else math.nan
        if not np.isfinite(gc):
            # the crossover's estimate at this mu from the curves' law on the same packing
            here = table[(table["packing"] == r["packing"]) & ok]
            gc = float((here["crossover_per_mu"]).median() * r["mu"]) if len(here) else math.nan
        estimate = 4 * (gi - g_0) * gc * max(a - gc, 0.0) / (math.pi * a * a)
        cycle_rows.append({"id": r["id"], "packing": r["packing"], "kind": r["kind"], "mu": r["mu"], "amplitude": a, "loss_modulus": r["loss_modulus"],
                           "coulomb_estimate": estimate, "visibility": (gi / g_0) * (gc / a) if g_0 > 0 else math.nan})
    cycle_table = pd.DataFrame(cycle_rows, columns=["id", "packing", "kind", "mu", "amplitude", "loss_modulus", "coulomb_estimate", "visibility"])
    if len(cycle_table):
        ax.scatter(cycle_table["coulomb_estimate"], cycle_table["loss_modulus"])
        good = cycle_table[(cycle_table["coulomb_estimate"] > 0) & np.isfinite(cycle_table["coulomb_estimate"])]
        if len(good):
            x = np.geomspace(good["coulomb_estimate"].min(), good["coulomb_estimate"].max(), 10)
            ax.plot(x, x, "k--", lw=1)
            r = good["loss_modulus"] / good["coulomb_estimate"]
            lines.append(f"cycle G'' over its Coulomb estimate 4 (g_inf - g_0) gamma_c (gamma_0 - gamma_c) / (pi gamma_0^2): {', '.join(f'{v:.3g}' for v in r)}")
        log_where_positive(ax, cycle_table["coulomb_estimate"], cycle_table["loss_modulus"])
    ax.set(xlabel="4 (g_inf - g_0) gamma_c (gamma_0 - gamma_c) / (pi gamma_0^2)", ylabel="G''", title="cycle loss modulus against the Coulomb estimate")
    ax = axes[1, 1]
    packings = done(jobs, "packing").set_index("id")
    ratio_rows = []
    for pid, gi in g_inf.items():
        if pid in g0.index and pid in packings.index and g0[pid] > 0:
            ratio_rows.append({"packing": pid, "alpha": packings.loc[pid, "alpha"], "pressure": column(packings.loc[[pid]], "pressure").iloc[0], "g_inf_over_g_0": gi / g0[pid]})
    ratios = pd.DataFrame(ratio_rows, columns=["packing", "alpha", "pressure", "g_inf_over_g_0"])
    for alpha, rows in ratios.groupby("alpha"):
        ax.scatter(rows["pressure"], rows["g_inf_over_g_0"], color=colours.get(alpha, "k"), label=f"alpha {alpha:g}")
    log_where_positive(ax, ratios["pressure"], ratios["g_inf_over_g_0"])
    ax.set(xlabel="packing pressure", ylabel="g_inf / g_0", title="g_inf / g_0 against pressure")
    onsets = sliding_onsets(campaign)
    ax = axes[1, 2]
    for alpha, rows in onsets.groupby("alpha"):
        ax.scatter(rows["mu"], rows["onset_over_estimate"], color=colours.get(alpha, "k"), label=f"alpha {alpha:g}")
    log_where_positive(ax, onsets["mu"], onsets["onset_over_estimate"])
    ax.set(xlabel="mu", ylabel="onset of sliding / (mu <f_n> / (k_t delta_t/gamma))", title="where the start-up begins to slide")
    # per alpha and packing pressure target (a packing made at a phi: its own pressure)
    onsets["pressure_group"] = column(onsets, "pressure_target").fillna(onsets["packing_pressure"])
    for (alpha, pressure), rows in onsets.groupby(["alpha", "pressure_group"], dropna=False):
        r = rows["onset_over_estimate"]
        lines.append(f"onset of sliding over the slip estimate, alpha {alpha:g}, pressure {pressure:.3g}: median {r.median():.3g} ({r.min():.3g} to {r.max():.3g}, {len(r)} curve(s))")
    fig.tight_layout()
    return Drawn(fig, {"": table, "cycles": cycle_table, "ratios": ratios, "onsets": onsets}, lines)


def sliding_onsets(campaign) -> pd.DataFrame:
    """Every zero-rate frictional start-up that resolves its onset of sliding (`analysis.sliding_onset`,
    against its packing's infinite-friction start-up, both read off their series by [`linear_range_of`]),
    with the onset over the slip estimate `mu <f_n>/(k_t delta_t/gamma)` (the stored `crossover_estimate`)."""
    jobs = campaign.jobs
    starts = done(jobs, "quasistatic")
    starts = starts[~(column(starts, "cycles") > 0)]  # start-ups, not cycles
    mu = column(starts, "mu")
    columns = ["id", "packing", "kind", "alpha", "mu", "pressure_target", "packing_pressure", "sliding_onset", "crossover_estimate", "onset_over_estimate"]
    infinite = {r["packing"]: linear_range_of(campaign, r) for _, r in infinite_friction_moduli(jobs).iterrows()}
    rows = []
    for (_, r), m, estimate, target, pressure in zip(
        starts.iterrows(), mu, column(starts, "crossover_estimate"), column(starts, "pressure_target"), column(starts, "packing_pressure")
    ):
        if not (0 < m < INFINITE_FRICTION and estimate > 0 and r["packing"] in infinite):
            continue
        onset = analysis.sliding_onset(linear_range_of(campaign, r), infinite[r["packing"]])
        if onset == onset:
            rows.append({"id": r["id"], "packing": r["packing"], "kind": r["kind"], "alpha": r["alpha"], "mu": m,
                         "pressure_target": target, "packing_pressure": pressure, "sliding_onset": onset,
                         "crossover_estimate": estimate, "onset_over_estimate": onset / estimate})
    return pd.DataFrame(rows, columns=columns)


FIGURES = [
    (1, "g_inf_vs_z", "g_inf against z with g_0 and the z_0 fit", fig_g_inf),
    (2, "displacements_vs_z", "(delta_t/gamma)^2 and (delta_n/gamma)^2 against z", fig_displacements),
    (3, "side_modulus_vs_z", "side-contact modulus g_s against z", fig_side_modulus),
    (4, "nonaffine_vs_z", "(delta_y/gamma)^2 against z", fig_nonaffine),
    (5, "stress_strain", "stress against strain over mu, and sigma/gamma against gamma/mu", fig_stress_strain),
    (6, "cycle", "the strain cycle", fig_cycle),
    (7, "viscous", "viscous dissipation at mu = 0", fig_viscous),
    (8, "packings", "phi_J alpha and z of the packings against alpha", fig_packings),
    (9, "crossover_law", "the crossover against the packing's forces, and what follows from it", fig_crossover_law),
]


def draw_all(campaign, out: pathlib.Path, only: Optional[List[int]] = None, say=print) -> Dict[int, List[pathlib.Path]]:
    """Every figure the store can give into `out`; returns the files written per figure number."""
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    for number, name, title, draw in FIGURES:
        if only and number not in only:
            continue
        try:
            drawn = draw(campaign)
        except Missing as why:
            say(f"figure {number} ({title}) skipped: {why}")
            continue
        stem = out / f"fig{number}_{name}"
        files = [stem.with_suffix(".png"), stem.with_suffix(".pdf")]
        for f in files:
            drawn.figure.savefig(f, dpi=150)
        plt.close(drawn.figure)
        for key, table in drawn.csv.items():
            path = pathlib.Path(f"{stem}_{key}.csv" if key else f"{stem}.csv")
            table.to_csv(path, index=False)
            files.append(path)
        written[number] = files
        say(f"figure {number} ({title}): {', '.join(f.name for f in files)}")
        for line in drawn.lines:
            say(f"  {line}")
    return written


def main(argv=None) -> int:
    from .store import StoreError, open as open_store, together

    p = argparse.ArgumentParser(prog="python -m rodpack.figures", description=__doc__.split("\n\n")[0])
    p.add_argument("store", nargs="+", help="the store folder (with campaign.h5) or its campaign.h5; several are read as one")
    p.add_argument("--out", help="folder for the figures (default STORE/figures, the first store's)")
    p.add_argument("--only", help="figure numbers, e.g. 1,5")
    p.add_argument("--campaign", help="draw only the jobs this campaign file asked for (its spec hash or name; default: every job of the store)")
    a = p.parse_args(argv)
    matplotlib.use("Agg")  # files only; a library user keeps their own backend
    try:
        campaign = open_store(a.store[0], campaign=a.campaign) if len(a.store) == 1 else together(*a.store, campaign=a.campaign)
    except (StoreError, ValueError) as e:
        print(f"rodpack.figures: {e}", file=sys.stderr)
        return 2
    out = pathlib.Path(a.out) if a.out else campaign.root / "figures"
    only = [int(x) for x in a.only.split(",")] if a.only else None
    print(f"campaign {campaign.name!r}, store {campaign.root}: {len(campaign.jobs)} jobs, figures into {out}")
    draw_all(campaign, out, only)
    return 0


if __name__ == "__main__":
    sys.exit(main())
