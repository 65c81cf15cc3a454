//! # rodpack-protocols
//!
//! The four protocols of MODEL.md, written against the engine's [`Backend`](rodpack_engine::backend::Backend)
//! trait only, so each runs unchanged on every backend:
//!
//! | protocol | what it does | home |
//! |---|---|---|
//! | prepare | random centres and axes (or random sequential addition compressed in steps), FIRE with the elastic law, optionally rescaled to a target pressure; energy, pressure, z, rattlers, jammed or not | [`prepare`], [`pressure_search`] |
//! | frictional preparation | compression with MD under the frictional law (springs carried), relaxation with the springs kept, the balance and the contacts at the Coulomb cap | [`frictional_prepare`] |
//! | ramp | friction on, constant strain rate; log + linear samples; the paper's `g`, `g_s`, crossover, plateau, displacements per strain | [`ramp`] |
//! | oscillate | `gamma_0 sin(omega t)`; per cycle G', G'', loop work against dissipation | [`oscillate`] |
//! | quasistatic | affine strain steps + FIRE; the `mu = 0` quasistatic line and `g_0` | [`quasistatic`] |
//!
//! Shared pieces: what a run records at a sample ([`sample`]), the sample-by-sample runs that ramps and oscillations are ([`sampled`]), the
//! stint-by-stint runs that quasistatic runs and the frictional preparation are ([`stints`]), sample
//! schedules ([`sampling`]), the time step a run asks for and its resolution when it starts ([`time_step_rule`]), the analysis of stress-strain data ([`analysis`]) and the default window of
//! its small-strain fits ([`modulus_window`]), and
//! what every result carries beside its physics: cost, error indicators, progress ([`record`]), and the
//! suite of stiff and extreme requests every backend must survive or refuse ([`stability`]).
//!
//! ```
//! use rodpack_engine::prelude::*;
//! use rodpack_protocols::{prepare::{prepare, PrepareSpec}, ramp::{RampRun, RampSpec}};
//!
//! let spec = PrepareSpec::new(150, 1.0, 0.78, 1);
//! let mut engine = CpuBackend::new(spec.initial_configuration().unwrap(), ContactParameters::elastic(), CpuOptions::default()).unwrap();
//! let packing = prepare(&mut engine, &FireOptions { force_tolerance: 1e-8, ..Default::default() }).unwrap();
//! assert!(packing.jammed);
//! // slow enough that the start-up transient ends well below the strain 1e-3 where the modulus window ends
//! let ramp = RampRun::start(&mut engine, RampSpec::new(ContactParameters::standard(0.5), 1e-5, 1e-3)).unwrap();
//! let result = ramp.run(&mut engine, &mut |_| {}).unwrap();
//! assert!(result.curve.modulus.unwrap().modulus > 0.0, "{:?}", result.curve.analysis_warnings);
//! // the ramp is too short for the large-strain regime: no crossover, and the warning says how far to go
//! assert!(result.curve.crossover_strain.is_none());
//! ```
//!
//! A blow-up inside the engine comes back as [`record::ProtocolError::Engine`] with the engine's diagnosis
//! (step, particle, likely cause). The protocols print nothing; callers get [`record::Progress`] through a
//! callback. What they do not do: files, campaigns, job identity (that is `rodpack-campaign`).

pub mod analysis;
pub mod curve;
pub mod frictional_prepare;
pub mod linear_response;
pub mod modulus_window;
pub mod oscillate;
pub mod prepare;
pub mod pressure_search;
pub mod quasistatic;
pub mod ramp;
pub mod record;
pub mod sample;
pub mod sampled;
pub mod sampling;
pub mod stability;
pub mod stints;
pub mod time_step_rule;
