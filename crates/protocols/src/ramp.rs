//! ramp: from a packing at rest, switch on the frictional law and shear at a constant rate.
//!
//! The run is a small state machine ([`RampRun`]) that advances the backend from one sample to the next;
//! it and the backend's exported state are all that is needed to continue exactly where it stopped.

use crate::curve::Curve;
use crate::modulus_window::WindowInputs;
#[cfg(test)]
use crate::modulus_window::CROSSOVER_PER_MU;
use crate::record::{check_energy_budget, invalid, momentum_per_particle, Cost, ErrorIndicators, Meter, Progress, ProtocolError};
use crate::sample::Sample;
use crate::sampled::SampledRun;
use crate::sampling::{sample_steps, strain_schedule, StrainSampling};
use crate::time_step_rule::{choose_time_step, TimeStepRule};
use rodpack_engine::backend::Backend;
use rodpack_engine::contact::ContactParameters;
use rodpack_engine::contact_forces::{contact_forces, ContactForces};
use rodpack_engine::drive::Drive;
use rodpack_engine::observables::{EnergyBudget, Observables};
use rodpack_engine::vec3::Real;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RampSpec {
    pub law: ContactParameters,
    /// `gammadot` (the paper's default is `1e-7`).
    pub strain_rate: Real,
    pub final_strain: Real,
    pub sampling: StrainSampling,
    /// `None`: the default step of the law.
    pub time_step: Option<Real>,
    /// Window of the small-strain fits (modulus, side-contact modulus, displacements per strain); `None`:
    /// the default of [`crate::modulus_window`], below the crossover and past the start-up transient.
    pub modulus_window: Option<(Real, Real)>,
}

impl RampSpec {
    pub fn new(law: ContactParameters, strain_rate: Real, final_strain: Real) -> Self {
        RampSpec { law, strain_rate, final_strain, sampling: StrainSampling::default(), time_step: None, modulus_window: None }
    }
}

/// A ramp in progress: the schedule, the samples so far and the cost so far. `S` is [`Sample`];
/// `RampRun<Sample<()>>` is the run as its checkpoints of format 1 kept it, before the samples held their
/// contact forces ([`RampRun::before_forces`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RampRun<S = Sample> {
    pub spec: RampSpec,
    /// Sample steps, counted from the start of the ramp.
    pub sample_steps: Vec<u64>,
    pub samples: Vec<S>,
    /// Strain and stress at the start.
    pub initial: Observables,
    /// The start's normal forces (the crossover's scale).
    pub start_forces: ContactForces,
    pub meter: Meter,
    /// The step over the network's stability limit at the start (the indicator, `ErrorIndicators`).
    #[serde(alias = "time_step_over_limit")]
    pub time_step_over_network_limit: Real,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RampResult {
    pub spec: RampSpec,
    pub initial: Observables,
    /// The start's normal forces (the crossover's scale: [`crate::modulus_window::SlidingScale`]).
    pub start_forces: ContactForces,
    pub samples: Vec<Sample>,
    /// The curve and what is read from it (one analysis for ramps and quasistatic runs); its window is
    /// `spec.modulus_window`, or derived from `mu`, the rate and the box.
    pub curve: Curve,
    pub cost: Cost,
    pub indicators: ErrorIndicators,
}

impl RampResult {
    /// The analysis of a ramp's samples. `inputs` give what the default window is derived from.
    pub fn analyse(
        spec: RampSpec,
        initial: Observables,
        start_forces: ContactForces,
        samples: Vec<Sample>,
        cost: Cost,
        indicators: ErrorIndicators,
        inputs: &WindowInputs,
    ) -> Self {
        let curve = Curve::analyse(&initial, &samples, spec.law.mu, spec.modulus_window, inputs);
        RampResult { spec, initial, start_forces, samples, curve, cost, indicators }
    }

    /// The headline numbers by their store names, `NaN` where not measured (`curve.analysis_warnings` says why).
    pub fn headline(&self) -> Vec<(&'static str, Real)> {
        self.curve.headline()
    }
}

impl RampRun {
    /// Switch on the law, mark the reference point and impose the rate. The backend should hold a packing at rest.
    pub fn start(backend: &mut dyn Backend, spec: RampSpec) -> Result<Self, ProtocolError> {
        RampRun::start_sampling_also_at(backend, spec, &[])
    }

    /// [`RampRun::start`], with samples also at the steps nearest `strains` (since the start; those of
    /// snapshots), merged into the schedule: each is then a sample, at the step [`crate::sampling::step_of`] gives.
    pub fn start_sampling_also_at(backend: &mut dyn Backend, spec: RampSpec, strains: &[Real]) -> Result<Self, ProtocolError> {
        RampRun::start_by_rule(backend, spec, spec.time_step.map(TimeStepRule::Fixed), strains)
    }

    /// [`RampRun::start_sampling_also_at`] with the step chosen by `rule` (none: the law's default) on this
    /// packing's contact network, measured once ([`choose_time_step`]); `spec.time_step` becomes the step
    /// chosen, so that a resumed run keeps it.
    pub fn start_by_rule(
        backend: &mut dyn Backend,
        mut spec: RampSpec,
        rule: Option<TimeStepRule>,
        strains: &[Real],
    ) -> Result<Self, ProtocolError> {
        if !(spec.strain_rate > 0.0 && spec.strain_rate.is_finite()) {
            return Err(invalid("ramp", format!("strain_rate = {} must be positive", spec.strain_rate)));
        }
        if !(spec.final_strain > 0.0 && spec.final_strain.is_finite()) {
            return Err(invalid("ramp", format!("final_strain = {} must be positive", spec.final_strain)));
        }
        backend.set_law(spec.law)?;
        let chosen = choose_time_step(backend, rule)?;
        spec.time_step = rule.map(|_| chosen.time_step);
        backend.mark_reference();
        backend.set_drive(Drive::Steady { rate: spec.strain_rate });
        let per_step = spec.strain_rate * backend.time_step();
        let mut steps = sample_steps(&strain_schedule(spec.final_strain, &spec.sampling), per_step);
        if let Some(&beyond) = strains.iter().find(|&&g| !(g > 0.0 && g <= spec.final_strain)) {
            return Err(invalid("ramp", format!("a sample at strain {beyond} lies outside (0, final_strain = {}]", spec.final_strain)));
        }
        steps.extend(sample_steps(strains, per_step));
        steps.sort_unstable();
        steps.dedup();
        Ok(RampRun {
            sample_steps: steps,
            samples: Vec::new(),
            initial: backend.observe(),
            start_forces: contact_forces(&backend.export_state()),
            meter: Meter::default(),
            time_step_over_network_limit: chosen.time_step / chosen.stability_limit,
            spec,
        })
    }

    /// Advance to the end, reporting progress after every sample.
    pub fn run(mut self, backend: &mut dyn Backend, progress: &mut dyn FnMut(&Progress)) -> Result<RampResult, ProtocolError> {
        self.run_to_end(backend, progress)?;
        Ok(self.finish(backend))
    }

    pub fn finish(self, backend: &dyn Backend) -> RampResult {
        let last = self.samples.last().cloned().unwrap_or_default();
        let indicators = ErrorIndicators {
            energy_balance_relative: last.energies.relative_balance_residual(),
            energy_budget: Some(EnergyBudget::between(&self.initial.energies, &last.energies)),
            max_overlap_ratio: self.samples.iter().map(|o| o.max_overlap_ratio).fold(0.0, Real::max),
            time_step_over_network_limit: self.time_step_over_network_limit,
            fire_residual: None,
            momentum_per_particle: momentum_per_particle(self.samples.iter().map(|s| &s.observed), backend.particle_count()),
        };
        let law = self.spec.law;
        let inputs = WindowInputs::of(
            &backend.export_state().configuration,
            &self.start_forces,
            law.mu,
            law.k_t,
            self.spec.strain_rate,
            backend.time_step(),
        );
        RampResult::analyse(self.spec, self.initial, self.start_forces, self.samples, self.meter.cost(backend), indicators, &inputs)
    }
}

impl<S> RampRun<S> {
    /// The run with each sample carried by `f` (between the formats of its samples).
    pub fn map_samples<T>(self, f: impl FnMut(S) -> T) -> RampRun<T> {
        RampRun {
            spec: self.spec,
            sample_steps: self.sample_steps,
            samples: self.samples.into_iter().map(f).collect(),
            initial: self.initial,
            start_forces: self.start_forces,
            meter: self.meter,
            time_step_over_network_limit: self.time_step_over_network_limit,
        }
    }
}

impl RampRun<Sample<()>> {
    /// A run kept before its samples held their contact forces (format 1), carried on with them unknown.
    pub fn before_forces(self) -> RampRun {
        self.map_samples(Sample::before_forces)
    }
}

impl RampRun {
    /// Steps since the start at the last sample (0 before the first).
    pub fn steps_done(&self) -> u64 {
        self.samples.last().map(|o| o.step - self.initial.step).unwrap_or(0)
    }
}

impl SampledRun for RampRun {
    fn is_done(&self) -> bool {
        self.samples.len() == self.sample_steps.len()
    }

    fn steps_to_next_sample(&self) -> Result<u64, ProtocolError> {
        let target = *self.sample_steps.get(self.samples.len()).ok_or_else(|| invalid("ramp", "the ramp is already complete"))?;
        // a checkpoint whose run does not match its state (a file mixed up by hand) is reported, not a panic
        target.checked_sub(self.steps_done()).ok_or_else(|| {
            invalid(
                "ramp",
                format!("the run has done {} steps, past its next sample at step {target}: state and run do not match", self.steps_done()),
            )
        })
    }

    fn record_sample(&mut self, backend: &mut dyn Backend) -> Result<&Sample, ProtocolError> {
        let sample = Sample::of(backend);
        let e0 = &self.initial.energies;
        check_energy_budget(backend, &sample, e0.potential() + e0.kinetic())?;
        self.samples.push(sample);
        Ok(self.samples.last().unwrap())
    }

    fn meter(&mut self) -> &mut Meter {
        &mut self.meter
    }

    fn samples(&self) -> &[Sample] {
        &self.samples
    }

    fn progress(&self) -> Progress {
        Progress {
            protocol: "ramp",
            samples_done: self.samples.len(),
            samples_total: self.sample_steps.len(),
            strain: self.samples.last().map(|o| o.strain - self.initial.strain).unwrap_or(0.0),
            steps_per_second: self.meter.steps_per_second(),
            minimisation: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::modulus_window::SlidingScale;
    use crate::sampling::strain_schedule;

    /// A ramp's samples with the stress `sigma(gamma)`, its side-contact part a fixed share of it, and
    /// displacements `delta_t = 0.3 gamma`, `delta_n = 0.02 gamma`, `delta_y = 0.1 gamma + 1e-7`.
    fn synthetic(mu: Real, inputs: &WindowInputs, strains: &[Real], sigma: &dyn Fn(Real) -> Real) -> RampResult {
        let sampling = StrainSampling { smallest_strain: strains[0], per_decade: 10, linear: 20 };
        let spec = RampSpec { sampling, ..RampSpec::new(ContactParameters::standard(mu), 1e-7, *strains.last().unwrap()) };
        let initial = Observables { shear_stress: 2.5e-5, shear_stress_side: 2e-5, ..Default::default() };
        let samples = strains
            .iter()
            .map(|&g| {
                Sample::without_forces(Observables {
                    strain: g,
                    shear_stress: initial.shear_stress + sigma(g),
                    shear_stress_side: initial.shear_stress_side + 0.8 * sigma(g),
                    spring_mean_square: (0.3 * g).powi(2),
                    reference_overlap_change_mean_square: (0.02 * g).powi(2),
                    nonaffine_y_mean_square: (0.1 * g + 1e-7).powi(2),
                    ..Default::default()
                })
            })
            .collect();
        RampResult::analyse(spec, initial, ContactForces::default(), samples, Cost::default(), ErrorIndicators::default(), inputs)
    }

    fn no_transient(mu: Real) -> WindowInputs {
        WindowInputs { mu, strain_rate: 0.0, box_length: 20.0, mass_density: 0.1, strain_per_step: 0.0, sliding: None }
    }

    fn piecewise(gamma: Real, gamma_c: Real, g_inf: Real, g_0: Real) -> Real {
        if gamma <= gamma_c {
            g_inf * gamma
        } else {
            (g_inf - g_0) * gamma_c + g_0 * gamma
        }
    }

    #[test]
    fn the_headline_results_of_the_papers_model_curve() {
        // gamma_c = 0.05 mu, as the default window assumes; samples as a ramp's schedule
        let strains = strain_schedule(0.1, &StrainSampling { smallest_strain: 1e-9, per_decade: 10, linear: 20 });
        for gamma_c in [1e-6, 1e-5, 1e-4, 1e-3, 1e-2] {
            for ratio in [10.0, 100.0, 1000.0] {
                let (g_inf, g_0) = (0.02, 0.02 / ratio);
                let mu = gamma_c / CROSSOVER_PER_MU;
                let r = synthetic(mu, &no_transient(mu), &strains, &|g| piecewise(g, gamma_c, g_inf, g_0));
                let what = format!("gamma_c {gamma_c} ratio {ratio}: {:?}", r.curve.analysis_warnings);
                let c = r.curve.crossover_strain.expect(&what);
                assert!((c / gamma_c - 1.0).abs() < 0.1, "{what}: {c}");
                let g = r.curve.modulus.unwrap();
                assert!((g.modulus / g_inf - 1.0).abs() < 1e-9 && g.intercept.abs() < 1e-12 * g_inf, "{what}");
                assert!((r.curve.side_contact_modulus.unwrap().modulus / (0.8 * g_inf) - 1.0).abs() < 1e-9, "{what}");
                let large = r.curve.large_strain_line.unwrap();
                assert!((large.modulus / g_0 - 1.0).abs() < 1e-6 && (large.intercept / ((g_inf - g_0) * gamma_c) - 1.0).abs() < 1e-6);
                for (value, want) in [
                    (r.curve.tangential_displacement_per_strain, 0.3),
                    (r.curve.normal_overlap_change_per_strain, 0.02),
                    (r.curve.nonaffine_y_per_strain, 0.1),
                ] {
                    assert!((value.unwrap() / want - 1.0).abs() < 1e-6, "{what}: {value:?} vs {want}");
                }
                assert!(r.curve.analysis_warnings.is_empty(), "{what}");
                let h = r.headline();
                assert_eq!(h.iter().find(|(n, _)| *n == "crossover_strain").unwrap().1, c);
                assert_eq!(h.iter().find(|(n, _)| *n == "modulus_window_hi").unwrap().1, g.window.1);
            }
        }
    }

    /// Near jamming the crossover lies 20 times below the paper's `0.05 mu`: a window that ends a tenth
    /// below `0.05 mu` ends past it (and says so), the one from the packing's forces ends below it; the
    /// scaled crossover of the paper's curve with the springs growing as the estimate assumes is 1.
    #[test]
    fn the_window_from_the_packings_forces_ends_below_a_crossover_that_the_papers_estimate_overshoots() {
        let strains = strain_schedule(0.1, &StrainSampling { smallest_strain: 1e-9, per_decade: 10, linear: 20 });
        let (mu, g_inf, g_0) = (0.1, 0.02, 2e-4);
        // f_n = 5e-4, k_t = 2/7 and an affine tangential growth 0.7 per strain: gamma_c = 0.0025 mu
        let sliding = SlidingScale { mean_normal_force: 5e-4, k_t: 2.0 / 7.0, affine_tangential_per_strain: 0.7 };
        let gamma_c = mu * sliding.crossover_per_mu();
        assert!((gamma_c / 2.5e-4 - 1.0).abs() < 1e-12);
        let sigma = |g: Real| piecewise(g, gamma_c, g_inf, g_0);
        let paper = synthetic(mu, &no_transient(mu), &strains, &sigma);
        assert!(paper.curve.modulus_window.unwrap().window.1 > gamma_c, "{:?}", paper.curve.modulus_window);
        assert!(paper.curve.analysis_warnings.iter().any(|w| w.contains("above")), "{:?}", paper.curve.analysis_warnings);
        let own = synthetic(mu, &WindowInputs { sliding: Some(sliding), ..no_transient(mu) }, &strains, &sigma);
        let w = own.curve.modulus_window.unwrap();
        assert!((w.crossover_estimate / gamma_c - 1.0).abs() < 1e-12 && w.window.1 <= 0.1 * gamma_c * (1.0 + 1e-9), "{w:?}");
        assert!(own.curve.analysis_warnings.is_empty(), "{:?}", own.curve.analysis_warnings);
        assert!((own.curve.modulus.unwrap().modulus / g_inf - 1.0).abs() < 1e-9);
        let c = own.curve.crossover_strain.unwrap();
        assert!((c / gamma_c - 1.0).abs() < 0.1, "{c}");
        // the synthetic springs grow as 0.3 gamma: scaled = gamma_c k_t 0.3 / (mu f_n) = (c / gamma_c) 0.3 / 0.7
        let scaled = own.curve.scaled_crossover_strain.unwrap();
        assert!((scaled / (c / gamma_c * 0.3 / 0.7) - 1.0).abs() < 1e-6, "{scaled}");
        let h = own.headline();
        assert_eq!(h.iter().find(|(n, _)| *n == "crossover_strain_scaled").unwrap().1, scaled);
        // no packing scale, no scaled crossover
        assert!(paper.curve.scaled_crossover_strain.is_none());
        // the estimate is a result even where no window could be made of it (samples from 1e-4 only)
        let late: Vec<Real> = strains.iter().copied().filter(|g| *g >= 1e-4).collect();
        let none = synthetic(mu, &WindowInputs { sliding: Some(sliding), ..no_transient(mu) }, &late, &sigma);
        assert!(none.curve.modulus_window.is_none());
        assert_eq!(none.headline().iter().find(|(n, _)| *n == "crossover_estimate").unwrap().1, gamma_c);
    }

    #[test]
    fn the_crossover_is_proportional_to_mu_when_the_curve_is() {
        // sigma(gamma; mu) = mu F(gamma / mu), sampled at strains proportional to mu, with a smooth crossover
        let base = strain_schedule(0.1, &StrainSampling { smallest_strain: 1e-8, per_decade: 10, linear: 20 });
        let at = |mu: Real| {
            let strains: Vec<Real> = base.iter().map(|g| g * mu / 0.01).collect();
            let gamma_c = CROSSOVER_PER_MU * mu;
            let sigma = |g: Real| 2e-4 * g + (0.02 - 2e-4) * gamma_c * (g / gamma_c).tanh();
            synthetic(mu, &no_transient(mu), &strains, &sigma).curve.crossover_strain.unwrap()
        };
        let one = at(0.01);
        assert!((one / 5e-4 - 1.0).abs() < 0.01, "{one}");
        for mu in [1e-7, 1e-5, 1e-3, 0.1] {
            assert!((at(mu) / (one * mu / 0.01) - 1.0).abs() < 1e-9, "mu {mu}: {} vs {}", at(mu), one * mu / 0.01);
        }
    }

    #[test]
    fn the_default_window_skips_the_start_up_transient_that_a_fit_over_the_first_decade_takes_in() {
        // the case, frictionless: slope 5 g at the start relaxing to g over a strain 4e-5, a residual
        // shear stress 2.5e-5 in the packing; samples from 1e-6, 10 per decade
        let g = 0.0065;
        let strains = strain_schedule(2e-3, &StrainSampling { smallest_strain: 1e-6, per_decade: 10, linear: 20 });
        let sigma = |x: Real| g * x + 4.0 * g * 4e-5 * (1.0 - (-x / 4e-5).exp());
        // alpha 5, N 800, phi 0.585 at rate 1e-6: L = 22.5, rho = 0.0704, L / c = 74, transient to 2.2e-4
        let inputs =
            WindowInputs { mu: 0.0, strain_rate: 1e-6, box_length: 22.5, mass_density: 0.0704, strain_per_step: 0.0, sliding: None };
        let r = synthetic(0.0, &inputs, &strains, &sigma);
        let w = r.curve.modulus_window.unwrap();
        assert!((w.transient_strain / 2.2e-4 - 1.0).abs() < 0.05, "{w:?}");
        let fit = r.curve.modulus.unwrap();
        assert!((fit.modulus / g - 1.0).abs() < 0.01, "{fit:?}");
        assert!(
            r.curve.crossover_strain.is_none() && r.curve.analysis_warnings[0].contains("frictionless"),
            "{:?}",
            r.curve.analysis_warnings
        );
        // what the old default did: through the origin over the first decade
        let (x, y): (Vec<Real>, Vec<Real>) =
            r.curve.strain.iter().zip(&r.curve.stress_change).filter(|(x, _)| **x <= 1e-5 * 1.0001).unzip();
        let old = x.iter().zip(&y).map(|(a, b)| a * b).sum::<Real>() / x.iter().map(|a| a * a).sum::<Real>();
        assert!(old > 4.0 * g, "{old}");
    }

    /// A window that a user sets where the stress falls gives no modulus (NaN, with the reason), not a
    /// negative one that averages in with the others.
    #[test]
    fn a_falling_stress_over_a_given_window_is_no_modulus() {
        let strains = strain_schedule(0.01, &StrainSampling { smallest_strain: 1e-6, per_decade: 10, linear: 20 });
        let mut r = synthetic(0.0, &no_transient(0.0), &strains, &|g| -0.059 * g);
        assert!(r.curve.modulus.is_none(), "{:?}", r.curve.modulus);
        let spec = RampSpec { modulus_window: Some((1e-5, 1e-4)), ..r.spec };
        r = RampResult::analyse(
            spec,
            r.initial.clone(),
            r.start_forces,
            r.samples.clone(),
            Cost::default(),
            ErrorIndicators::default(),
            &no_transient(0.0),
        );
        assert!(r.curve.modulus.is_none(), "{:?}", r.curve.modulus);
        assert!(
            r.curve.analysis_warnings.iter().any(|w| w.contains("not a modulus") && w.contains("-5.900e-2")),
            "{:?}",
            r.curve.analysis_warnings
        );
        assert!(r.headline().iter().find(|(k, _)| *k == "modulus").is_some_and(|(_, v)| v.is_nan()));
    }

    #[test]
    fn missing_results_say_why_once() {
        // samples from 1e-5: nothing below a tenth of the crossover estimate 0.05 mu = 5e-6
        let strains = strain_schedule(0.01, &StrainSampling { smallest_strain: 1e-5, per_decade: 10, linear: 20 });
        let r = synthetic(1e-4, &no_transient(1e-4), &strains, &|g| 0.02 * g);
        assert!(r.curve.modulus.is_none() && r.curve.crossover_strain.is_none() && r.curve.nonaffine_y_per_strain.is_none());
        assert_eq!(r.curve.analysis_warnings.len(), 1, "{:?}", r.curve.analysis_warnings);
        assert!(
            r.curve.analysis_warnings[0].starts_with("modulus, crossover_strain, side_contact_modulus,"),
            "{:?}",
            r.curve.analysis_warnings
        );
        // every measured result is missing; the crossover's estimate (the paper's 0.05 mu here: no packing) is not
        for (name, value) in r.headline() {
            assert_eq!(value.is_nan(), name != "crossover_estimate", "{name} {value}");
        }
        assert_eq!(r.curve.crossover_estimate, 0.05 * 1e-4);
    }
}
