"""The fits behind the figures, on synthetic data with known answers."""
import math

import numpy as np
import pandas as pd
import pytest

from rodpack import analysis


def test_zero_crossing_of_a_line_in_z():
    z = np.array([7.0, 8.0, 9.5, 11.0])
    fit = analysis.zero_crossing_fit(z, 0.02 * (z - 6.3))
    assert fit.z0 == pytest.approx(6.3, abs=1e-12) and fit.slope == pytest.approx(0.02, rel=1e-12) and fit.points == 4
    rng = np.random.default_rng(1)
    z = np.linspace(7, 12, 40)
    noisy = analysis.zero_crossing_fit(z, 0.02 * (z - 6.3) * (1 + 0.01 * rng.standard_normal(40)))
    assert noisy.z0 == pytest.approx(6.3, abs=0.05)
    assert math.isnan(analysis.zero_crossing_fit([8.0, 8.0], [0.1, 0.2]).z0)  # one z: no fit
    assert math.isnan(analysis.zero_crossing_fit([8.0, math.nan], [0.1, 0.2]).z0)


def test_power_law_of_known_exponent():
    x = np.geomspace(1, 1e4, 30)
    fit = analysis.power_law_fit(x, 2.5 * x**0.13)
    assert fit.exponent == pytest.approx(0.13, abs=1e-12) and fit.prefactor == pytest.approx(2.5, rel=1e-12)
    # non-positive points are left out, not fitted
    y = 2.5 * x**0.13
    y[3] = -1.0
    assert analysis.power_law_fit(x, y).points == 29 and analysis.power_law_fit(x, y).exponent == pytest.approx(0.13, abs=1e-12)


def viscous_response(t, eps=0.13, g0_over_ct=1e-3, hump=True):
    """`F = x^eps + (g_0/c_t) t` with a hump from the first collisions at `t ~ 1`."""
    f = t**eps + g0_over_ct * t
    return f * (1 + (3 * np.exp(-((np.log(t)) ** 2)) if hump else 0))


def test_the_early_time_window_skips_the_hump_and_the_elastic_regime():
    t = np.geomspace(0.1, 1e6, 200)
    elastic = 1e-3
    f = viscous_response(t, g0_over_ct=elastic)
    w = analysis.early_time_window(t, f, elastic)
    assert t[w].min() >= analysis.EARLY_TIME_START
    assert (f[w] >= analysis.VISCOUS_DOMINANCE * elastic * t[w]).all()
    # contiguous: once the elastic part caught up, no later sample is taken
    assert np.all(np.diff(np.flatnonzero(w)) == 1)
    fit = analysis.power_law_fit(t[w], f[w])
    # the elastic part, at most a tenth of the stress in the window, steepens the slope a little
    assert fit.exponent == pytest.approx(0.13, abs=0.03)
    assert fit.points > 30
    # pure power law past the hump: exact
    pure = viscous_response(t, g0_over_ct=0.0, hump=False)
    assert analysis.power_law_fit(t[w], pure[w]).exponent == pytest.approx(0.13, abs=1e-12)
    # without g_0: one decade from the start
    w2 = analysis.early_time_window(t, f)
    assert t[w2].min() >= 10 and t[w2].max() <= 100 and w2.sum() > 10


def test_the_collapse_constant_of_crossovers_proportional_to_mu():
    mu = np.array([1e-5, 1e-4, 1e-3, 1e-2, 1e-1])
    c = analysis.crossover_collapse(mu, 0.05 * mu)
    assert c.per_mu == pytest.approx(0.05, rel=1e-12) and c.spread == pytest.approx(0, abs=1e-12) and c.points == 5
    scatter = analysis.crossover_collapse(mu, 0.05 * mu * np.array([0.5, 2.0, 1.0, 0.5, 2.0]) ** 0.5)
    # factors whose geometric mean is one: the same constant, with the scatter in the spread
    assert scatter.per_mu == pytest.approx(0.05, rel=1e-12) and scatter.spread == pytest.approx(np.std(np.log10([0.5, 2, 1, 0.5, 2]) / 2))
    assert analysis.crossover_collapse([1e-3, 0], [math.nan, 1e-4]).points == 0


def test_the_model_of_the_collapse():
    x = np.array([1e-3, 0.049, 0.1, 1.0])
    y = analysis.collapse_model(x, g_inf=2.0, g_0=0.01)
    np.testing.assert_allclose(y, [2.0, 2.0, 0.01 + 2.0 * 0.5, 0.01 + 2.0 * 0.05])


def test_the_last_cycle_of_an_oscillation():
    period, cycles, per = 2 * math.pi / 0.3, 3, 16
    t = np.arange(1, cycles * per + 1) * period / per
    last = analysis.last_cycle(t, period, cycles)
    assert last.sum() == per + 1 and t[last].min() == pytest.approx(2 * period) and t[last].max() == pytest.approx(3 * period)
    # the omega the job recorded, never one derived here from the strain rate
    assert analysis.oscillation_period({"strain_rate": 1e-4, "amplitude": 1e-3, "omega": 2.0}) == pytest.approx(math.pi)
    assert analysis.oscillation_period({"omega": 5.0, "result_omega": 2.0}) == pytest.approx(math.pi)
    assert analysis.oscillation_period({"omega": 2.0, "result_omega": math.nan}) == pytest.approx(math.pi)
    with pytest.raises(ValueError, match="records no omega"):
        analysis.oscillation_period({"strain_rate": 1e-4, "amplitude": 1e-3})


def test_the_jamming_estimate_brackets_phi_j():
    packings = pd.DataFrame(
        {
            "alpha": [5, 5, 5, 5, 10, 10, 20],
            "phi": [0.40, 0.45, 0.50, 0.55, 0.30, 0.35, 0.2],
            "jammed": [False, False, True, True, True, True, False],
        }
    )
    est = analysis.jamming_estimate(packings).set_index("alpha")
    assert est.loc[5, "phi_J"] == 0.50 and est.loc[5, "phi_below"] == 0.45
    assert est.loc[10, "phi_J"] == 0.30 and math.isnan(est.loc[10, "phi_below"])
    assert math.isnan(est.loc[20, "phi_J"]) and est.loc[20, "phi_below"] == 0.2


def test_the_start_of_a_run():
    s = pd.DataFrame({"strain": [0.0, 1e-5, 2e-5], "shear_stress": [3e-4, 4e-4, 5e-4]})
    assert analysis.recorded_start(s, "shear_stress") == (3e-4, "first sample")
    later = s.iloc[1:].reset_index(drop=True)
    assert analysis.recorded_start(later, "shear_stress", {"initial_shear_stress": 2.9e-4}) == (2.9e-4, "initial_shear_stress")
    assert analysis.recorded_start(later, "shear_stress")[1] == "none"
    gamma = np.array([1e-4, 2e-4, 3e-4, 4e-4])
    assert analysis.extrapolated_start(gamma, 7e-5 + 0.02 * gamma) == pytest.approx(7e-5, rel=1e-9)
    assert analysis.extrapolated_start(gamma, 7e-5 + 0.02 * gamma + 1e3 * (gamma > 3.5e-4)) == pytest.approx(7e-5, rel=1e-9)


def test_the_linear_range_of_a_curve_that_softens():
    # sigma = G gamma / (1 + gamma / gamma_s): its secant from gamma_0 (0 or the first sample), G gamma_s^2 /
    # ((gamma_s + gamma) (gamma_s + gamma_0)), is largest at the first strain counted, gamma_c (ten times the
    # first positive one), and 5 % below that at gamma_s / 19 + gamma_c / 0.95
    g, gamma_s = 0.1, 1e-5
    strain = np.geomspace(1e-9, 1e-3, 121)
    gamma_c = strain[strain >= 10 * strain[0]][0]
    stress = 2e-6 + g * strain / (1 + strain / gamma_s)
    got = analysis.linear_range(np.concatenate([[0.0], strain]), np.concatenate([[2e-6], stress]))
    assert got.modulus == pytest.approx(g, rel=2e-3)
    assert got.limit == pytest.approx(gamma_s / 19 + gamma_c / 0.95, rel=3e-3)
    # a series that begins at its first increment (a quasistatic run's) reads the same
    later = analysis.linear_range(strain, stress)
    assert later.modulus == pytest.approx(g, rel=2e-3) and later.limit == pytest.approx(gamma_s / 19 + gamma_c / 0.95, rel=3e-3)
    # the limit scales with gamma_s
    assert analysis.linear_range(strain, g * strain / (1 + strain / 1e-6)).limit == pytest.approx(1e-6 / 19 + gamma_c / 0.95, rel=3e-3)
    # and it does not come from the first decade, where a relaxation's residual is a large share of the load
    noisy = stress.copy()
    noisy[1:20] += 0.2 * g * strain[1:20] * np.where(np.arange(1, 20) % 2, 1, -1)
    assert analysis.linear_range(strain, noisy).limit == pytest.approx(later.limit, rel=1e-12)


def test_the_linear_range_of_a_start_pulled_down_by_its_residual_and_of_a_straight_line():
    strain = np.geomspace(1e-8, 1e-3, 51)
    # the first sample's stress is too high by a relaxation's residual e: the secants, G / (1 + gamma /
    # gamma_s) - e / gamma nearly, rise to their largest value p, a little below G, then soften, falling
    # 5 % below p at gamma_s (G / (0.95 p) - 1)
    g, gamma_s, residual = 0.1, 1e-4, 0.1 * 0.3 * strain[0]
    stress = g * strain / (1 + strain / gamma_s)
    stress[0] += residual
    got = analysis.linear_range(strain, stress)
    peak = max(g / (1 + x / gamma_s) - residual / x for x in np.geomspace(1e-7, 1e-3, 100001))
    assert got.modulus == pytest.approx(peak, rel=1e-3) and peak == pytest.approx(g, rel=0.02)
    assert got.limit == pytest.approx(gamma_s * (g / (0.95 * peak) - 1), rel=0.02)
    assert (stress[1] - stress[0]) / (strain[1] - strain[0]) < 0.09  # and the first secant is well below it
    straight = analysis.linear_range(strain, 0.05 * strain)
    assert straight.modulus == pytest.approx(0.05, rel=1e-9) and math.isnan(straight.limit)
    assert math.isnan(analysis.linear_range(strain, -0.05 * strain).modulus)  # a falling curve has none
    assert math.isnan(analysis.linear_range([1e-8, 2e-8, 2e-7], [0.0, 1e-9, 1e-8]).modulus)  # too few samples past the first decade


def test_the_onset_of_sliding_is_read_where_the_curve_resolves_it():
    strain = np.geomspace(1e-9, 1e-3, 121)
    gamma_c = strain[strain >= 10 * strain[0]][0]

    def softening(g, gamma_s):
        return analysis.linear_range(strain, g * strain / (1 + strain / gamma_s))

    infinite = softening(0.1, 1e-4)
    # sliding from 1e-6 on a packing whose network softens from 1e-4: the onset is the curve's limit
    onset = analysis.sliding_onset(softening(0.1, 1e-6), infinite)
    assert onset == pytest.approx(1e-6 / 19 + gamma_c / 0.95, rel=3e-3)
    # a curve that starts below g_inf slid before its counted samples; one above it was not relaxed
    assert math.isnan(analysis.sliding_onset(softening(0.08, 1e-6), infinite))
    assert math.isnan(analysis.sliding_onset(softening(0.12, 1e-6), infinite))
    # a curve that bends where the network bends: the network's softening, not the onset
    assert math.isnan(analysis.sliding_onset(softening(0.1, 5e-5), infinite))
    # a curve that softens from its first counted samples on: its limit is where the counting began
    reference = analysis.LinearRange(0.1, 1e-4, 1e-8, 40)
    assert math.isnan(analysis.sliding_onset(analysis.LinearRange(0.1, 3e-8, 1e-8, 40), reference))
    assert analysis.sliding_onset(analysis.LinearRange(0.1, 6e-8, 1e-8, 40), reference) == 6e-8
    # an infinite-friction curve linear to its end bounds nothing
    assert analysis.sliding_onset(softening(0.1, 5e-5), analysis.linear_range(strain, 0.1 * strain)) == pytest.approx(5e-5 / 19 + gamma_c / 0.95, rel=3e-3)


def test_the_linear_range_through_noise():
    strain = np.geomspace(1e-8, 1e-3, 51)
    rng = np.random.default_rng(7)
    # a straight line with 2 % noise in every sample has not softened: no limit
    for _ in range(20):
        assert math.isnan(analysis.linear_range(strain, 0.05 * strain * (1 + 0.02 * rng.standard_normal(len(strain)))).limit)
    # a softening curve with noise of 0.3 % of the load at the first counted strain (1e-7): nine in ten
    # limits within 0.8 to 1.1 of the noise-free one (the limit is as precise as the secants are smooth)
    clean = 0.1 * strain / (1 + strain / 1e-4)
    exact = analysis.linear_range(strain, clean).limit
    limits = [analysis.linear_range(strain, clean + 0.003 * 0.1 * 1e-7 * rng.standard_normal(len(strain))).limit / exact for _ in range(100)]
    low, high = np.percentile(limits, [5, 95])
    assert 0.8 < low and high < 1.1, (low, high)
    # one outlier sample does not set the modulus (the running median)
    spiked = clean.copy()
    spiked[20] *= 1.5
    assert analysis.linear_range(strain, spiked).modulus == pytest.approx(analysis.linear_range(strain, clean).modulus, rel=1e-3)
    assert math.isnan(analysis.linear_range([], []).modulus) and math.isnan(analysis.linear_range([1e-8, math.nan], [0.0, 1.0]).modulus)
