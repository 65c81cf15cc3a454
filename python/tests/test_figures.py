"""The figures: on a synthetic campaign whose answers are known (z_0, gamma_c/mu, eps), on a store with
nothing but packings (every other figure skipped with the keys to add), on the real store, and through
`rodpack campaign figures` on the quickstart's campaign."""
import math
import os
import pathlib
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from conftest import RODPACK, ROOT, STORE_CAMPAIGN, make_store

from rodpack import figures
from rodpack.store import StoreError, Together

G0 = {5: 4e-4, 10: 1e-4}  # the frictionless modulus of every packing of that alpha
Z0 = {5: 6.2, 10: 6.4}  # g_inf = 0.01 (z - z_0)
EPS = 0.13
SIGMA0 = 2e-4  # the packing's residual shear stress, which every figure must take out
CAP_FRACTION = 0.25  # the paper's f of every packing: z_c = 8.5
FORCE, SPRING = 0.01, 1.0  # <f_n> and delta_t/gamma of the friction sweep: gamma_c/mu = 0.05 = (0.05 / 0.035) <f_n>/(k_t delta_t/gamma)


class Synthetic:
    """A campaign with the interface the figures use (`jobs`, `series(id)`), from the paper's model."""

    def __init__(self, only_packings=False):
        rows, self.data = [], {}
        packings = [(5, 0.40, 0.0, False), (5, 0.50, 7.0, True), (5, 0.55, 8.0, True), (5, 0.60, 9.0, True), (10, 0.30, 7.5, True), (10, 0.35, 9.5, True)]
        for k, (alpha, phi, z, jammed) in enumerate(packings):
            pid = f"p{k}"
            rows.append({"id": pid, "kind": "packing", "status": "done", "alpha": alpha, "phi": phi, "n": 100, "seed": 1, "contact_number": z, "jammed": jammed,
                         "one_cap_rod_fraction": CAP_FRACTION, "pressure": 1e-3 * (z - 6)})
            if only_packings or not jammed:
                continue
            shared = {"packing": pid, "alpha": alpha, "phi": phi, "n": 100, "seed": 1, "packing_contact_number": z, "k_t": 2 / 7, "c_n": 0.5}
            g_inf = 0.01 * (z - Z0[alpha])
            rows.append(
                dict(shared, id=f"r{k}", kind="ramp", status="done", mu=10.0, c_t=0.05, strain_rate=1e-7, final_strain=1e-3, modulus=g_inf,
                     tangential_displacement_per_strain=0.1 * alpha, normal_overlap_change_per_strain=0.3,
                     side_contact_modulus=0.9 * g_inf, nonaffine_y_per_strain=0.05 * alpha)
            )
            # a faster duplicate, to be left out by pick_most_accurate
            rows.append(dict(rows[-1], id=f"r{k}fast", strain_rate=1e-5, modulus=2 * g_inf))
            rows.append(dict(shared, id=f"q{k}", kind="quasistatic", status="done", strain_step=1e-4, modulus=G0[alpha]))
            gamma = np.arange(1, 11) * 1e-4
            self.data[f"q{k}"] = pd.DataFrame({"time": 0 * gamma, "strain": gamma, "shear_stress": SIGMA0 + G0[alpha] * gamma})
            self.data[f"r{k}"] = self.data[f"r{k}fast"] = self.ramp(g_inf, G0[alpha], math.inf, 1e-7)
        if not only_packings:
            self.add_busy_packing(rows, "p5", 10, 0.35, 9.5)
        self.jobs = pd.DataFrame(rows)

    @staticmethod
    def ramp(g_inf, g_0, gamma_c, rate):
        gamma = np.geomspace(1e-7, 1e-1, 61)
        sigma = g_inf * np.minimum(gamma, gamma_c) + g_0 * np.maximum(gamma - gamma_c, 0)
        return pd.DataFrame({"time": gamma / rate, "strain": gamma, "shear_stress": SIGMA0 + sigma})

    def add_busy_packing(self, rows, pid, alpha, phi, z):
        """Ramps over mu, an oscillation and the viscous sweep on one packing."""
        shared = {"packing": pid, "alpha": alpha, "phi": phi, "packing_contact_number": z, "c_n": 0.5, "status": "done"}
        g_inf, g_0 = 0.01 * (z - Z0[alpha]), G0[alpha]
        for k, mu in enumerate([1e-5, 1e-4, 1e-3, 1e-2, 1e-1]):
            rows.append(dict(shared, id=f"mu{k}", kind="ramp", mu=mu, c_t=0.05, strain_rate=1e-7, final_strain=0.1, modulus=g_inf, crossover_strain=0.05 * mu,
                             k_t=2 / 7, start_mean_normal_force=FORCE, tangential_displacement_per_strain=SPRING, plateau_stress=(g_inf - g_0) * 0.05 * mu,
                             crossover_strain_scaled=0.05 * (2 / 7) * SPRING / FORCE, crossover_estimate=mu * FORCE / ((2 / 7) * SPRING),
                             large_strain_modulus=g_0))
            self.data[f"mu{k}"] = self.ramp(g_inf, g_0, 0.05 * mu, 1e-7)
        rate, amplitude, cycles = 1e-7, 1e-4, 3
        omega = rate / amplitude
        t = np.arange(1, 16 * cycles + 1) * 2 * math.pi / omega / 16
        gamma = amplitude * np.sin(omega * t)
        rows.append(dict(shared, id="osc", kind="oscillate", mu=1e-5, amplitude=amplitude, strain_rate=rate, cycles=cycles, c_t=0.05, omega=omega))
        self.data["osc"] = pd.DataFrame({"time": t, "strain": gamma, "shear_stress": SIGMA0 + g_0 * gamma + 1e-6 * np.cos(omega * t)})
        # the zero-rate limit: a frictional quasistatic start-up with the ramps' crossover, and a cycle at the
        # oscillation's amplitude and mu (a parallelogram: elastic g_inf, then sliding at +-sigma_y)
        rows.append(dict(shared, id="qs-mu", kind="quasistatic", mu=1e-2, strain_step=1e-3, final_strain=0.1, modulus=g_inf, crossover_strain=0.05 * 1e-2,
                         crossover_estimate=1e-2 * FORCE / ((2 / 7) * SPRING)))
        self.data["qs-mu"] = self.ramp(g_inf, g_0, 0.05 * 1e-2, 1e-7).assign(time=np.nan)
        # its infinite-friction start-up at zero rate, linear to its end: the onset's reference
        rows.append(dict(shared, id="qs-inf", kind="quasistatic", mu=10.0, strain_step=1e-4, final_strain=1e-3, modulus=g_inf))
        self.data["qs-inf"] = self.ramp(g_inf, g_0, math.inf, 1e-7).assign(time=np.nan)
        up = np.linspace(0, amplitude, 11)[1:]
        legs = np.concatenate([up, amplitude - 2 * up, -amplitude + 2 * up])
        sigma_y, loop = g_inf * 0.3 * amplitude, []
        for k, g in enumerate(legs):
            previous = loop[-1] if loop else 0.0
            step = g - (legs[k - 1] if k else 0.0)
            loop.append(float(np.clip(previous + g_inf * step, -sigma_y, sigma_y)))
        loss = 4 * sigma_y * (amplitude - sigma_y / g_inf) / (math.pi * amplitude**2)  # the parallelogram's G''
        rows.append(dict(shared, id="qs-cycle", kind="quasistatic", mu=1e-5, strain_step=amplitude / 10, final_strain=amplitude, cycles=1, modulus=g_inf,
                         loss_modulus=loss))
        self.data["qs-cycle"] = pd.DataFrame({"time": np.nan, "strain": legs, "shear_stress": SIGMA0 + np.array(loop)})
        for c_t in (0.05, 0.5, 2.0):
            for r in (1e-6, 1e-7):
                ident = f"v{c_t}-{r}"
                rows.append(dict(shared, id=ident, kind="ramp", mu=0.0, c_t=c_t, strain_rate=r, final_strain=1e-2))
                time = np.geomspace(0.1, 1e6, 120)
                x = time / c_t
                stress = c_t * r * (x**EPS + g_0 * x)
                self.data[ident] = pd.DataFrame({"time": time, "strain": r * time, "shear_stress": SIGMA0 + stress})

    def series(self, ident):
        return self.data[ident]


def draw(campaign, out, only=None):
    lines = []
    written = figures.draw_all(campaign, out, only, say=lines.append)
    return written, lines


def number_after(lines, pattern):
    hits = [float(m.group(1)) for line in lines for m in [re.search(pattern, line)] if m]
    assert hits, (pattern, lines)
    return hits


def test_the_synthetic_campaign_gives_back_its_numbers(tmp_path):
    written, lines = draw(Synthetic(), tmp_path)
    assert sorted(written) == list(range(1, 10)), lines
    for files in written.values():
        assert {f.suffix for f in files} >= {".png", ".pdf", ".csv"} and all(f.stat().st_size > 0 for f in files)
    # figure 1: z_0 per alpha, from the most accurate ramp of each packing
    assert number_after(lines, r"alpha 5: z_0 = ([\d.]+)") == [pytest.approx(6.2, abs=1e-3)]
    assert number_after(lines, r"alpha 10: z_0 = ([\d.]+)") == [pytest.approx(6.4, abs=1e-3)]
    fig1 = pd.read_csv(tmp_path / "fig1_g_inf_vs_z.csv")
    assert (fig1["quantity"] == "g_inf").sum() == 5 and (fig1["quantity"] == "g_0 (quasistatic)").sum() == 5
    # figure 2: delta_t ~ 0.1 gamma l collapses over l^2
    fig2 = pd.read_csv(tmp_path / "fig2_displacements_vs_z.csv")
    np.testing.assert_allclose(fig2.loc[fig2["quantity"] == "delta_t_sq_over_l_sq", "value"], 0.01)
    # figure 5: gamma_c = 0.05 mu; stresses measured from the start (sigma(0) taken out)
    assert number_after(lines, r"gamma_c = ([\d.e-]+) mu") == [pytest.approx(0.05, rel=1e-9)]
    fig5 = pd.read_csv(tmp_path / "fig5_stress_strain.csv")
    small = fig5[(fig5["mu"] == 1e-1) & (fig5["strain"] < 1e-3)]
    np.testing.assert_allclose(small["shear_stress_change"] / small["strain"], 0.01 * (9.5 - 6.4), rtol=1e-6)
    # figure 5 draws the zero-rate start-ups beside the ramps (61 samples each, at mu = 1e-2 and 10, and the
    # cycle's 10 up to its first reversal), and the one with a crossover enters the collapse (six curves)
    assert set(fig5["protocol"]) == {"ramp", "quasistatic"} and (fig5["protocol"] == "quasistatic").sum() == 61 + 61 + 10
    assert any("over 6 ramp(s) and zero-rate curve(s)" in line for line in lines), lines
    # figure 6: the last of three cycles, closed; and the quasistatic cycle's loop (one cycle: 21 samples from +A)
    fig6 = pd.read_csv(tmp_path / "fig6_cycle.csv")
    assert fig6.loc[fig6["protocol"] == "oscillate", "last_cycle"].sum() == 17
    assert fig6.loc[fig6["protocol"] == "quasistatic", "last_cycle"].sum() == 21
    # figure 7: eps of the early-time power law, every curve and all together; the elastic part (up to a
    # tenth of the stress in the window) steepens it a little, most for the smallest c_t
    eps = number_after(lines, r"eps = ([\d.]+) over")
    assert len(eps) == 7 and all(EPS <= e < EPS + 0.035 for e in eps), eps
    # figure 8: phi_J bracketed per alpha
    fit8 = pd.read_csv(tmp_path / "fig8_packings_fit.csv").set_index("alpha")
    assert fit8.loc[5, "phi_J"] == 0.5 and fit8.loc[5, "phi_below"] == 0.4 and fit8.loc[10, "phi_J"] == 0.3
    # and z against the paper's z_c = 8 + 2 f: jammed z 7, 8, 9, 7.5, 9.5 against 8.5
    assert number_after(lines, r"z - \(8 \+ 2 f\) over 5 jammed packing\(s\): mean ([-\d.e]+)") == [pytest.approx(-0.3, abs=1e-9)]
    # figure 9: the five ramps' crossover 0.05 mu over <f_n>/(k_t delta_t/gamma) = 0.035, no scatter
    assert number_after(lines, r"gamma_c/mu = ([\d.e-]+) <f_n>") == [pytest.approx(0.05 / 0.035, rel=1e-3)]
    assert number_after(lines, r"geometric scatter x([\d.e-]+)") == [pytest.approx(1.0, abs=1e-9)]
    fig9 = pd.read_csv(tmp_path / "fig9_crossover_law.csv")
    assert len(fig9) == 6  # the five ramps and the zero-rate start-up with a crossover
    np.testing.assert_allclose(fig9["plateau_stress"].dropna() / fig9["g_gamma_c"][fig9["plateau_stress"].notna()], 1 - G0[10] / (0.01 * 3.1), rtol=1e-9)
    # g_inf / g_0 per packing, from the mu = 10 ramps and the frictionless quasistatic runs
    # the cycles' Coulomb estimate: the quasistatic cycle's amplitude is its final strain, its gamma_c the
    # ramp's at the same mu on its packing (0.05 mu), g_inf and g_0 its packing's
    cycles9 = pd.read_csv(tmp_path / "fig9_crossover_law_cycles.csv").set_index("id")
    g_inf5, gc, a = 0.01 * (9.5 - 6.4), 0.05 * 1e-5, 1e-4
    assert cycles9.loc["qs-cycle", "coulomb_estimate"] == pytest.approx(4 * (g_inf5 - G0[10]) * gc * (a - gc) / (math.pi * a * a), rel=1e-9)
    # the onset of sliding, on the zero-rate start-up (ramps are read over their windows): where the
    # piecewise-linear curve's secant from its first sample (1e-7) falls 5 % below g_inf,
    # (g_inf gamma_c + g_0 (gamma - gamma_c) - g_inf 1e-7) / (gamma - 1e-7) = 0.95 g_inf, at gamma_c = 0.05 mu
    onsets = pd.read_csv(tmp_path / "fig9_crossover_law_onsets.csv").set_index("id")
    assert list(onsets.index) == ["qs-mu"]
    g_inf5, g_05, gc = 0.01 * (9.5 - 6.4), G0[10], 0.05 * 1e-2
    gamma = (g_inf5 * gc - g_05 * gc - g_inf5 * 1e-7 + 0.95 * g_inf5 * 1e-7) / (0.95 * g_inf5 - g_05)
    assert onsets.loc["qs-mu", "onset_over_estimate"] == pytest.approx(gamma / (0.035 * 1e-2), rel=0.01)
    ratios = pd.read_csv(tmp_path / "fig9_crossover_law_ratios.csv").set_index("packing")
    np.testing.assert_allclose(ratios.loc["p1", "g_inf_over_g_0"], 0.01 * (7.0 - 6.2) / G0[5])


def figure_1_campaign():
    """The synthetic campaign with three alpha-10 packings of the MD compression beside the FIRE ones."""
    campaign = Synthetic()
    # z: (preparation mu, g_inf); mu 0 is the MD compression's own frictionless limit, not the paper's preparation
    frictional = {5.0: (1.0, 0.002), 6.0: (0.1, 0.006), 7.0: (0.0, 0.008)}
    rows = []
    # their curves soften from a small-strain modulus twice the stored one (the window's), as near jamming
    strain = np.geomspace(1e-7, 1e-3, 41)
    for k, (z, (mu_p, g)) in enumerate(frictional.items()):
        params = {"alpha": 10, "phi": 0.3, "n": 100, "seed": 1, "preparation_mu": mu_p, "compression_rate": 1e-4}
        shared = dict(params, packing=f"f{k}", packing_contact_number=z)
        rows.append(dict(params, id=f"f{k}", kind="packing", status="done", contact_number=z, jammed=True))
        rows.append(dict(shared, id=f"fq{k}", kind="quasistatic", status="done", mu=10.0, strain_step=1e-4, modulus=g))
        campaign.data[f"fq{k}"] = pd.DataFrame({"strain": strain, "shear_stress": 2 * g * strain / (1 + strain / 1e-5)})
        # g_0 on it (the springs dropped): not the paper's g_0 at this z
        rows.append(dict(shared, id=f"fg{k}", kind="quasistatic", status="done", strain_step=1e-4, modulus=1e-9))
    rows.append(dict(rows[-2], id="fr", kind="ramp", strain_rate=1e-7, c_t=0.05, final_strain=1e-3, modulus=1.0))
    campaign.jobs = pd.concat([campaign.jobs, pd.DataFrame(rows)], ignore_index=True)
    return campaign


def test_figure_1_sets_the_packings_jammed_with_friction_apart_and_fits_both_preparations(tmp_path):
    """Three alpha-10 packings of the MD compression, at preparation mu 1, 0.1 and 0 (z 5, 6, 7), their
    g_inf from zero-rate quasistatic start-ups at mu = 10 (and a ramp's on one, left out for it): the
    paper's fit stays its FIRE-prepared packings' (z_0 6.4), the fit over both preparations is the least
    squares of all five, and the g_0 of a compressed packing is not drawn at its z."""
    campaign = figure_1_campaign()
    written, lines = draw(campaign, tmp_path, only=[1])
    strain = np.geomspace(1e-7, 1e-3, 41)
    assert list(written) == [1], lines
    assert number_after(lines, r"alpha 10: z_0 = ([\d.]+)") == [pytest.approx(6.4, abs=1e-3)]
    z = np.array([7.5, 9.5, 5.0, 6.0, 7.0])
    g = np.array([0.01 * (7.5 - 6.4), 0.01 * (9.5 - 6.4), 0.002, 0.006, 0.008])
    slope, intercept = np.polyfit(z, g, 1)
    assert number_after(lines, r"alpha 10, both preparations: z_0 = ([\d.]+)") == [pytest.approx(-intercept / slope, abs=1e-3)]
    assert any("alpha 10: MD compression at mu 0: z 7.000 to 7.000 (1 packing(s))" in line for line in lines), lines
    assert any("alpha 10: MD compression at mu 1: z 5.000 to 5.000" in line for line in lines), lines
    fig1 = pd.read_csv(tmp_path / "fig1_g_inf_vs_z.csv")
    apart = fig1[fig1["quantity"] == "g_inf (MD compression)"].sort_values("z")
    assert list(apart["value"]) == [0.002, 0.006, 0.008] and list(apart["preparation_mu"]) == [1.0, 0.1, 0.0]
    # g_0 of the paper's packings only (5 of them), not of the compressed ones
    assert (fig1["quantity"] == "g_0 (quasistatic)").sum() == 5
    fits = pd.read_csv(tmp_path / "fig1_g_inf_vs_z_fit.csv")
    assert set(fits.loc[fits["alpha"] == 10, "over"]) == {"frictionless", "both preparations", "frictionless, small strain", "both preparations, small strain"}
    # at small strain, zero-rate curves only (a ramp's first samples hold its transient): of the FIRE
    # packings the one with a quasistatic start-up at mu = 10 (z 9.5, linear: its g_inf), and the
    # compressed packings' curves at twice their stored modulus (the largest secant from 1e-6 on:
    # 2 g gamma_s^2 / ((gamma_s + 1e-6)(gamma_s + 1e-7)))
    first = strain[strain >= 10 * strain[0]][0]
    small = 2 * g[2:] * 1e-10 / ((1e-5 + first) * (1e-5 + 1e-7))
    slope, intercept = np.polyfit(np.concatenate([[9.5], z[2:]]), np.concatenate([[g[1]], small]), 1)
    assert number_after(lines, r"alpha 10, both preparations, small strain: z_0 = ([\d.]+)") == [pytest.approx(-intercept / slope, abs=2e-3)]
    assert any("alpha 10, small strain: no z_0 fit (1 packing(s)" in line for line in lines), lines
    drawn = fig1[fig1["quantity"] == "g_inf (small strain)"].set_index("packing")["value"]
    np.testing.assert_allclose(drawn[["f0", "f1", "f2"]], small, rtol=1e-9)


class Part:
    """One store's share of a synthetic campaign, as `rodpack.together` takes a store."""

    def __init__(self, campaign, ids, name):
        self.jobs = campaign.jobs[campaign.jobs["id"].isin(ids)].reset_index(drop=True)
        self.data, self.name, self.root = campaign.data, name, pathlib.Path(name)

    def series(self, ident):
        ident = ident if isinstance(ident, str) else ident["id"]
        if ident not in set(self.jobs["id"]):
            raise StoreError(f"no job {ident} here")
        return self.data[ident]


def test_two_stores_read_together_draw_what_one_store_with_both_draws(tmp_path):
    """Figure 1 over the crossover study's FIRE packings and the frictional study's, kept in two stores
    (`python -m rodpack.figures A B`), prints the fits of the same jobs in one store, and each job's series
    comes from the store that holds it."""
    one = figure_1_campaign()
    _, lines = draw(one, tmp_path / "one", only=[1])
    frictional = [i for i in one.jobs["id"] if str(i).startswith("f")]
    fire = [i for i in one.jobs["id"] if i not in frictional]
    both = Together([Part(one, fire, "crossover"), Part(one, frictional, "frictional")])
    assert len(both.jobs) == len(one.jobs) and set(both.jobs["store"]) == {"crossover", "frictional"}
    _, together_lines = draw(both, tmp_path / "two", only=[1])
    assert together_lines[1:] == lines[1:] and any("both preparations, small strain" in line for line in lines)
    with pytest.raises(StoreError):
        both.series("no-such-job")


def test_an_oscillation_without_its_omega_skips_the_cycle_naming_it(tmp_path):
    c = Synthetic()
    c.jobs = c.jobs.drop(columns=["omega"])
    written, lines = draw(c, tmp_path, only=[6])
    assert not written
    assert any(line.startswith("figure 6 ") and "records no omega" in line for line in lines), lines


def test_g_0_comes_from_frictionless_quasistatic_runs_only():
    """A frictional quasistatic run (its own `mu`) is the zero-rate limit of a ramp, not the frictionless
    `g_0`: only runs without a law or at `mu = 0` give it, the one with the smallest step first."""
    def qs(packing, ident, modulus, mu=math.nan, step=1e-4):
        return {"kind": "quasistatic", "status": "done", "packing": packing, "alpha": 10.0, "phi": 0.44, "id": ident, "modulus": modulus, "mu": mu, "strain_step": step}

    jobs = pd.DataFrame(
        [
            qs("a", "frictional", 0.3, mu=0.01, step=1e-5),
            qs("a", "infinite", 0.4, mu=math.inf, step=1e-6),
            qs("a", "free", 0.05),
            qs("b", "zero", 0.06, mu=0.0),
            qs("c", "only frictional", 0.5, mu=10.0),
        ]
    )
    g_0 = figures.frictionless_moduli(jobs)
    assert dict(zip(g_0["packing"], g_0["g_0"])) == {"a": 0.05, "b": 0.06}
    assert set(figures.frictionless_quasistatic(jobs)["id"]) == {"free", "zero"}


def test_the_most_accurate_job_is_the_reports_reference():
    """The order of `rodpack campaign report` (crates/campaign/src/report.rs, `fineness`): strain rate, then
    the time step it ran with, then the FIRE tolerance, then f64 first; the table's order breaks a tie, and
    the final strain counts only after all of these. Each packing's pair differs where its name says, the
    more accurate job second in the table and worse in every later key."""
    def job(packing, ident, rate=1e-7, dt=0.01, tolerance=1e-10, precision="f64", final=1e-2):
        return {"packing": packing, "id": ident, "strain_rate": rate, "cost_time_step": dt, "fire_tolerance": tolerance, "precision": precision, "final_strain": final}

    table = pd.DataFrame(
        [
            job("rate", "fast", rate=1e-6, dt=0.001, tolerance=1e-12, final=0.1),
            job("rate", "slow", rate=1e-7, dt=0.02, tolerance=1e-6, precision="f32", final=1e-3),
            job("step", "long", dt=0.02, tolerance=1e-12, final=0.1),
            job("step", "short", dt=0.01, tolerance=1e-6, precision="f32", final=1e-3),
            job("tolerance", "loose", tolerance=1e-6, final=0.1),
            job("tolerance", "tight", tolerance=1e-10, precision="f32", final=1e-3),
            job("precision", "f32", precision="f32", final=0.1),
            job("precision", "f64", final=1e-3),
            job("final", "short ramp", final=1e-3),
            job("final", "long ramp", final=1e-2),
            job("tie", "first"),
            job("tie", "second"),
        ]
    )
    picked = figures.pick_most_accurate(table, ["packing"])
    assert dict(zip(picked["packing"], picked["id"])) == {
        "rate": "slow", "step": "short", "tolerance": "tight", "precision": "f64", "final": "long ramp", "tie": "first"
    }
    assert list(picked.index) == sorted(picked.index), "rows keep the table's order"


def test_a_store_of_packings_skips_the_rest_with_the_keys_to_add(tmp_path):
    written, lines = draw(Synthetic(only_packings=True), tmp_path)
    assert list(written) == [8]
    skipped = [line for line in lines if "skipped" in line]
    assert [int(line.split()[1]) for line in skipped] == [1, 2, 3, 4, 5, 6, 7, 9]
    for line in skipped:
        assert "law:" in line or "protocols:" in line, line


def test_results_the_store_lacks_are_named(tmp_path):
    c = Synthetic()
    c.jobs = c.jobs.drop(columns=["side_contact_modulus"])
    written, lines = draw(c, tmp_path, only=[3])
    assert not written
    assert any(line.startswith("figure 3 ") and "side_contact_modulus" in line for line in lines), lines


SUBSETS = {
    "no ramps at mu = 10": lambda j: j[~((j["kind"] == "ramp") & (j["mu"] == 10))],
    "no quasistatic runs": lambda j: j[j["kind"] != "quasistatic"],
    "no frictionless ramps": lambda j: j[~((j["kind"] == "ramp") & (j["mu"] == 0))],
    "no oscillation": lambda j: j[j["kind"] != "oscillate"],
    "one packing and its jobs": lambda j: j[(j["id"] == "p5") | (j.get("packing") == "p5")],
    "NaN results": lambda j: j.assign(**{c: math.nan for c in ("modulus", "crossover_strain", "side_contact_modulus")}),
}


@pytest.mark.parametrize("subset", sorted(SUBSETS))
def test_a_store_that_lacks_some_jobs_skips_or_draws_but_never_fails(subset, tmp_path):
    """Every figure either draws from what is left or says what is missing (figures.Missing): no other
    error, whichever part of the study a store lacks."""
    c = Synthetic()
    c.jobs = SUBSETS[subset](c.jobs).reset_index(drop=True)
    for number, name, title, fig in figures.FIGURES:
        try:
            drawn = fig(c)
        except figures.Missing as why:
            assert str(why), (subset, number)
            continue
        figures.plt.close(drawn.figure)


def env_with_package():
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "python"), os.environ.get("PYTHONPATH", "")]))


def test_the_command_on_a_real_store(store, tmp_path):
    out = tmp_path / "figures"
    run = subprocess.run([sys.executable, "-m", "rodpack.figures", str(store), "--out", str(out)], capture_output=True, text=True, env=env_with_package())
    assert run.returncode == 0, run.stderr
    for n in range(1, 9):
        assert re.search(rf"^figure {n} \(", run.stdout, re.M), run.stdout
    # what this store holds: moduli at mu = 10 and quasistatic g_0, ramps at mu = 0, a cycle, packings
    for n in (1, 5, 6, 7, 8):
        assert list(out.glob(f"fig{n}_*.png")) and list(out.glob(f"fig{n}_*.csv")), run.stdout
    assert "alpha 1: z_0 =" in run.stdout


QUICKSTART_PACKING = "packing: { n: 150, alpha: 1.0, phi: 0.76, seed: [1, 2], fire_tolerance: 1.0e-8 }\n"


def test_rodpack_campaign_figures_on_the_quickstart(tmp_path):
    """campaigns/quickstart.yaml's law and protocols, on packings of 150 rods (seconds instead of a
    minute); every figure drawn or skipped, none failing."""
    text = (ROOT / "campaigns" / "quickstart.yaml").read_text()
    block = re.search(r"^packing:\n(?:  .*\n)+", text, re.M)
    assert block, "the quickstart's packing block moved: update this test"
    text = text.replace(block.group(0), QUICKSTART_PACKING).replace("store: ../runs/quickstart", "store: store")
    make_store(tmp_path, text)
    run = subprocess.run([RODPACK, "campaign", "figures", str(tmp_path / "campaign.yaml")], capture_output=True, text=True, env=env_with_package())
    assert run.returncode == 0, run.stdout + run.stderr
    assert len(re.findall(r"^figure \d \(", run.stdout, re.M)) == 9, run.stdout
    out = tmp_path / "store" / "figures"
    assert (out / "fig5_stress_strain.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (out / "fig8_packings.pdf").exists()


def test_rodpack_campaign_figures_without_the_package_says_how_to_install_it(store, tmp_path):
    spec = tmp_path / "c.yaml"
    spec.write_text(STORE_CAMPAIGN.replace("store: store", f"store: {store}"))
    # an interpreter that cannot see the package: isolated mode ignores PYTHONPATH and the user's site
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "python3").write_text(f"#!/bin/sh\nexec {sys.executable} -I -S \"$@\"\n")
    (fake / "python3").chmod(0o755)
    env = dict(os.environ, PATH=f"{fake}{os.pathsep}{os.environ['PATH']}")
    run = subprocess.run([RODPACK, "campaign", "figures", str(spec)], capture_output=True, text=True, env=env)
    assert run.returncode != 0 and "pip install ./python" in run.stderr, run.stderr
