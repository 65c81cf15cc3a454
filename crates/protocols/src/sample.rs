//! What a protocol records at a sample point: the backend's [`Observables`] and the normal forces and cap
//! contacts of the state there ([`ContactForces`]: the median normal force, the mean branch, the virial
//! check, the paper's end-contact fractions), read off the exported state by the one
//! [`contact_forces`](rodpack_engine::contact_forces::contact_forces), so every backend gives the same
//! numbers (docs/observables.md, "At every sample").
//!
//! The backend's `observe` stays a reduction (it is called inside compressions and linear response, where
//! a sort of the forces would cost); the forces are taken only where a sample is kept. A `Sample` reads as
//! its observables (`Deref`), so `sample.shear_stress` is the backend's.

use rodpack_engine::backend::Backend;
use rodpack_engine::contact_forces::{contact_forces, ContactForces};
use rodpack_engine::observables::Observables;
use serde::{Deserialize, Serialize};
use std::ops::Deref;

/// One sample. `F` is [`ContactForces`]; `Sample<()>` is a sample as runs kept it before the forces were
/// recorded (their checkpoints' format 1: the same bytes as the bare `Observables`), read back by
/// [`Sample::before_forces`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample<F = ContactForces> {
    pub observed: Observables,
    pub forces: F,
}

impl Sample {
    /// The sample the backend stands at: its observables, and the forces of its exported state.
    pub fn of(backend: &dyn Backend) -> Self {
        Sample { observed: backend.observe(), forces: contact_forces(&backend.export_state()) }
    }

    /// A sample with these observables and no contact forces known (NaN; the count zero).
    pub fn without_forces(observed: Observables) -> Self {
        Sample { observed, forces: ContactForces::unknown() }
    }
}

/// Zero observables with their forces unknown (the last sample of a run that has none).
impl Default for Sample {
    fn default() -> Self {
        Sample::without_forces(Observables::default())
    }
}

impl Sample<()> {
    /// A sample kept before the forces were recorded: its forces are unknown.
    pub fn before_forces(self) -> Sample {
        Sample::without_forces(self.observed)
    }
}

impl<F> Deref for Sample<F> {
    type Target = Observables;
    fn deref(&self) -> &Observables {
        &self.observed
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prepare::{prepare, PrepareSpec};
    use crate::ramp::{RampRun, RampSpec};
    use crate::sampled::SampledRun;
    use rodpack_engine::contact::ContactParameters;
    use rodpack_engine::cpu::{CpuBackend, CpuOptions};
    use rodpack_engine::fire::FireOptions;

    /// Every sample of a frictional ramp holds the forces of its state, and they agree with the backend's
    /// own reduction where both count (the contacts, the pressure, the mean normal force): two computations,
    /// one from the device's slots and one from the exported state. The median lies below the mean (a
    /// force distribution with an exponential tail) and the virial check is of order one.
    #[test]
    fn a_ramps_samples_hold_the_forces_of_their_states() {
        let spec = PrepareSpec::new(150, 1.0, 0.76, 3);
        let mut b = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
        prepare(&mut b, &FireOptions { force_tolerance: 1e-9, ..Default::default() }).unwrap();
        let mut run = RampRun::start(&mut b, RampSpec::new(ContactParameters::standard(0.1), 1e-3, 2e-3)).unwrap();
        run.run_to_end(&mut b, &mut |_| {}).unwrap();
        assert!(run.samples.len() > 10);
        for s in &run.samples {
            let (o, f) = (&s.observed, &s.forces);
            assert!(o.contacts > 100 && f.contacts == o.contacts, "{} {}", f.contacts, o.contacts);
            assert!((f.pressure - o.pressure).abs() <= 1e-12 * o.pressure.abs(), "{} {}", f.pressure, o.pressure);
            assert!((f.mean_normal_force - o.mean_normal_force).abs() <= 1e-12 * o.mean_normal_force, "at strain {}", o.strain);
            assert!(f.median_normal_force > 0.0 && f.median_normal_force < f.mean_normal_force, "{f:?}");
            let virial = f.pressure / f.pressure_from_mean_force;
            assert!(virial > 0.5 && virial < 1.5, "{virial}");
        }
        // the forces change along the ramp: they are the sample's, not the start's copied
        let (first, last) = (&run.samples[0].forces, &run.samples.last().unwrap().forces);
        assert!(first.median_normal_force != last.median_normal_force);
    }

    /// A sample kept before the forces has the bytes of its bare observables, so the runs over
    /// `Sample<()>` read the checkpoints their formats wrote before the forces were recorded.
    #[test]
    fn a_sample_without_forces_has_the_bytes_of_its_observables() {
        let observed = Observables { step: 7, strain: 1e-3, shear_stress: 2e-5, contacts: 11, ..Default::default() };
        let old = bincode::serialize(&observed).unwrap();
        assert_eq!(bincode::serialize(&Sample { observed: observed.clone(), forces: () }).unwrap(), old);
        let back: Sample<()> = bincode::deserialize(&old).unwrap();
        let carried = back.before_forces();
        assert_eq!(carried.observed, observed);
        assert!(carried.forces.median_normal_force.is_nan() && carried.forces.contacts == 0);
        // and with the forces it is another layout: the formats are bumped
        assert_ne!(bincode::serialize(&Sample::without_forces(observed)).unwrap().len(), old.len());
    }
}
