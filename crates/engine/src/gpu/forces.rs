//! Evaluations at fixed state on the device (the CPU twins: `refresh_forces`, `set_law` and
//! `apply_affine_strain` in `cpu/mod.rs`): a law switch, and the affine step of the quasistatic protocol
//! (a shift of every centre, the rebuild rule, and the evaluation with the work it does).

use super::layout::{totals_mode, Buffer};
use super::{Params, Systems};
use crate::boundary::LeesEdwardsBox;
use crate::contact::ContactParameters;
use crate::error::EngineError;
use crate::state::TimeStepChoice;
use crate::vec3::Real;

impl Systems {
    /// Evaluate system `k`'s current law at its current state without stretching the springs, recorded.
    fn refresh_forces(&mut self, k: usize) -> Result<(), EngineError> {
        let params = self.refresh_params(k)?;
        self.write_params(&self.blocks_for(&[(k, params)]));
        self.submit(|pass, e| {
            e.bind(pass, 0);
            e.evaluate(pass);
        });
        self.hosts[k].touched();
        Ok(())
    }

    pub(super) fn set_law(&mut self, k: usize, law: ContactParameters) -> Result<(), EngineError> {
        let kind = law.kind().map_err(EngineError::InvalidLaw)?;
        if let TimeStepChoice::Fixed(dt) = self.hosts[k].time_step {
            self.check_time_step(k, dt, &law)?;
        }
        let h = &mut self.hosts[k];
        h.law = law;
        h.kind = kind;
        // springs start from zero when the new law has them and the old one had not
        if kind.has_spring() && !h.has_springs {
            h.has_springs = true;
            self.buffers.clear(&self.gpu, Buffer::Springs, k);
            self.buffers.clear(&self.gpu, Buffer::NewSprings, k);
        } else if !kind.has_spring() {
            h.has_springs = false;
        }
        let shapes = self.shapes.clone();
        self.hosts[k].update_time_step(&shapes);
        self.refresh_forces(k)
    }

    /// Shift every centre of system `k` affinely by `d_gamma y` along x, add `d_gamma` to the strain,
    /// rebuild by the usual rule, and evaluate (recorded) with the work of the step. Under a spring law the
    /// springs advance by the relative displacement of the contact points the shift makes (the CPU's
    /// `advance_springs_affinely`): the evaluation sees the rods at rest (`TOTALS_AFFINE` in forces.wgsl),
    /// no dashpots, the shear `d_gamma` over a spring time of 1, and its Coulomb losses are counted.
    pub(super) fn apply_affine_strain(&mut self, k: usize, d_gamma: Real) -> Result<(), EngineError> {
        let spring = self.hosts[k].kind.has_spring();
        self.hosts[k].strain += d_gamma;
        let mut resume = 0;
        loop {
            let refresh = self.refresh_params(k)?;
            let bx = LeesEdwardsBox { lengths: self.lengths, strain: self.hosts[k].strain };
            let params = Params {
                dg: d_gamma,
                offset: bx.lees_edwards_offset(),
                mode: totals_mode::AFFINE,
                resume,
                rebuild_always: resume | refresh.rebuild_always,
                ..refresh
            };
            let params = if spring { Params { c_n: 0.0, c_t: 0.0, rate: d_gamma, spring_dt: 1.0, shear: 1, ..params } } else { params };
            self.write_params(&self.blocks_for(&[(k, params)]));
            self.reset_status(k);
            self.submit(|pass, e| {
                e.bind(pass, 0);
                e.per_particle(pass, &e.p.affine_shift);
                e.rebuild(pass);
                e.evaluate(pass);
            });
            let words = self.read_status();
            if self.grow_rows_if_needed(&words, true)? {
                // the shift is done: redo the build with more room
                resume = 1;
                continue;
            }
            self.count_builds(&words);
            self.hosts[k].touched();
            return Ok(());
        }
    }
}
