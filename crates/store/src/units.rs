//! The unit of every parameter and headline result by name, for the `units` attributes of the store
//! (`campaign.h5:index/<column>`, `jobs/<id>.h5:results/units`). Units of the model: lengths in the small
//! diameter `d`, time in `sqrt(m/k_n)`, stress in `k_n/d`, energy in `k_n d^2`; `1` is dimensionless.

/// Before a shear job's result that is a quantity of its start (the packing's contact forces: `start_mean_normal_force`),
/// with the unit of the quantity.
pub const START: &str = "start_";

/// The unit of a parameter or result, `""` for a name this table does not know.
pub fn of(name: &str) -> &'static str {
    let name = name.strip_prefix("result_").unwrap_or(name);
    let name = name.strip_prefix(START).unwrap_or(name);
    match name {
        // parameters
        "n" | "seed" | "per_decade" | "linear" | "cycles" | "samples_per_cycle" => "1",
        "alpha" | "phi" | "mu" | "final_strain" | "smallest_strain" | "amplitude" | "strain_step" => "1",
        "k_n" => "k_n",
        "k_t" => "k_n",
        "c_n" | "c_t" => "sqrt(m k_n)",
        "strain_rate" | "omega" => "1/sqrt(m/k_n)",
        "time_step" => "sqrt(m/k_n)",
        "time_step_over_default" | "time_step_over_limit" | "time_step_per_period" => "1",
        "fire_tolerance" => "k_n d",
        "pressure_target" => "k_n/d",
        "pressure_tolerance" => "1",
        // results
        "energy" => "k_n d^2",
        "pressure" | "final_pressure" | "modulus" | "final_shear_stress" | "storage_modulus" | "loss_modulus" => "k_n/d",
        "plateau_stress" | "large_strain_modulus" | "side_contact_modulus" => "k_n/d",
        "contact_number" | "contact_number_without_rattlers" | "final_contact_number" | "end_contact_fraction" => "1",
        "end_contact_rod_fraction" | "rattlers" | "fire_iterations" => "1",
        "phi_reached" | "max_overlap_ratio" | "pressure_rescales" => "1",
        "crossover_strain" | "modulus_window_lo" | "modulus_window_hi" => "1",
        "crossover_estimate" | "crossover_strain_scaled" => "1",
        // the energy budget of a ramp, an oscillation or a quasistatic run, first sample to last
        "budget_work" | "budget_normal_energy_change" | "budget_tangential_energy_change" | "budget_kinetic_energy_change" => "k_n d^2",
        "budget_viscous_dissipation" | "budget_coulomb_dissipation" | "budget_residual" => "k_n d^2",
        // a state's contact forces (a packing's, and the start's of a shear job after START)
        "mean_normal_force" | "median_normal_force" => "k_n d",
        "mean_branch_length" | "affine_tangential_per_strain" => "d",
        "pressure_from_mean_force" => "k_n/d",
        "virial_ratio" | "one_cap_rod_fraction" | "both_caps_rod_fraction" => "1",
        // displacements per unit strain
        "tangential_displacement_per_strain" | "normal_overlap_change_per_strain" | "nonaffine_y_per_strain" => "d",
        "jammed" | "fire_converged" | "all_converged" | "overlap_unphysical" | "pressure_converged" | "pressure_start_shared" => {
            "1 (0 or 1)"
        }
        // a packing jammed with friction: its preparation law and rate, and what it has beside a packing's
        "preparation_mu" => "1",
        "preparation_k_n" | "preparation_k_t" => "k_n",
        "preparation_c_n" | "preparation_c_t" => "sqrt(m k_n)",
        "compression_rate" => "1/sqrt(m/k_n)",
        "at_cap_fraction" | "isostatic_contact_number" | "md_steps" | "relaxations" => "1",
        "tangential_energy" => "k_n d^2",
        "balance_max_force" | "balance_max_torque_over_half_length" => "k_n d",
        "stable" | "pressure_target_reached" => "1 (0 or 1)",
        _ => "",
    }
}

#[cfg(test)]
mod tests {
    /// Every headline result a job file can hold has a unit (the list of schemas/results.md).
    #[test]
    fn every_documented_result_has_a_unit() {
        let schema = include_str!("../../../schemas/results.md");
        let line = schema.lines().find(|l| l.starts_with("- `results/`")).expect("the results line");
        let start = schema.find(line).unwrap();
        let block: Vec<&str> =
            schema[start..].lines().enumerate().take_while(|(k, l)| *k == 0 || !l.starts_with("- ")).map(|(_, l)| l).collect();
        // the names outside the asides in parentheses (those explain, with the paper's symbols)
        let mut outside = String::new();
        let mut depth = 0usize;
        for c in block.join(" ").chars() {
            match c {
                '(' => depth += 1,
                ')' => depth = depth.saturating_sub(1),
                _ if depth == 0 => outside.push(c),
                _ => {}
            }
        }
        let is_name = |n: &&str| !n.is_empty() && n.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
        let names: Vec<&str> = outside.split('`').skip(1).step_by(2).filter(is_name).collect();
        assert!(names.len() >= 15, "{names:?}");
        for n in names {
            assert!(!super::of(n).is_empty(), "no unit for {n}");
        }
    }
}
