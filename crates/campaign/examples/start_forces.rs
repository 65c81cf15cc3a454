//! The normal forces and cap contacts of packings already in a store (written before their results held
//! them), and the crossover their forces predict under the standard law:
//!
//!     cargo run --release -p rodpack-campaign --example start_forces -- runs/quasistatic-alpha10 9ece29b660fcc77b
//!
//! Prints `<f_n>`, the median, the virial check, the affine tangential displacement per strain, the one-
//! and both-cap fractions and `gamma_c / mu = <f_n> / (k_t (delta_t/gamma)_affine)` at `k_t = 2/7`.

use rodpack_engine::contact::ContactParameters;
use rodpack_engine::contact_forces::contact_forces;
use rodpack_engine::state::SystemState;
use rodpack_protocols::modulus_window::SlidingScale;
use rodpack_store::Store;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some((root, ids)) = args.split_first() else {
        eprintln!("usage: start_forces STORE PACKING_ID...");
        std::process::exit(1);
    };
    let store = Store::to_read(std::path::Path::new(root));
    for id in ids {
        let (_, bytes) = store.read(id).expect("a readable job file");
        let (state, ()): (SystemState, ()) = rodpack_campaign::kept::decode(&bytes.expect("a packing's state")).expect("a packing's state");
        let f = contact_forces(&state);
        let estimate = SlidingScale::of(&f, ContactParameters::standard(0.0).k_t).map_or(f64::NAN, |s| s.crossover_per_mu());
        println!(
            "{id}: contacts {} mean_normal_force {:.4e} median {:.4e} branch {:.4} pressure {:.4e} from_mean_force {:.4e} \
             (virial ratio {:.3}) affine_tangential_per_strain {:.4} one_cap {:.4} both_caps {:.4} gamma_c/mu estimate {:.4e}",
            f.contacts,
            f.mean_normal_force,
            f.median_normal_force,
            f.mean_branch_length,
            f.pressure,
            f.pressure_from_mean_force,
            f.pressure / f.pressure_from_mean_force,
            f.affine_tangential_per_strain,
            f.one_cap_rod_fraction,
            f.both_caps_rod_fraction,
            estimate
        );
    }
}
