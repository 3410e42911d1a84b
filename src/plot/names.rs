//! Human names, with units, of the per-member keys and analysis outputs on
//! the sensitivity and operating-map figures.

use super::study::axis_label;

/// The human name of a per-member key or members.csv column with its unit,
/// and the factor from the file's unit to the shown one; metrics and other
/// columns as [`axis_label`] names them.
pub(crate) fn human_label(column: &str) -> (String, f64) {
    let named = match column {
        "contact.backlash_mm" => "design backlash B0 [mm]",
        "load.torque1_nm.mean" => "mean drive torque T1 [N m]",
        "load.torque1_nm.amplitude" => "drive torque fluctuation amplitude [N m]",
        "load.torque1_nm.frequency_rad_s" => "drive torque frequency [rad/s]",
        "load.torque1_nm.phase_rad" => "drive torque phase [rad]",
        "load.torque2_nm.mean" => "mean load torque T2 [N m]",
        "load.torque2_nm.amplitude" => "load torque fluctuation amplitude [N m]",
        "load.torque2_nm.frequency_rad_s" => "load torque frequency [rad/s]",
        "load.torque2_nm.phase_rad" => "load torque phase [rad]",
        "load.initial_omega_rad_s.0" => "initial speed of gear 1 [rad/s]",
        "load.initial_omega_rad_s.1" => "initial speed of gear 2 [rad/s]",
        "gears.face_width_mm" => "face width [mm]",
        "gears.inertia_kg_m2.0" => "inertia of gear 1 [kg m²]",
        "gears.inertia_kg_m2.1" => "inertia of gear 2 [kg m²]",
        "gears.youngs_modulus_mpa" => "Young's modulus [MPa]",
        "gears.poisson_ratio" => "Poisson ratio [-]",
        "gears.density_kg_m3" => "density [kg/m³]",
        "tolerances.centre_distance_deviation_mm" => "centre-distance deviation [mm]",
        "tolerances.thickness_reduction_mm.0" => "tooth-thickness reduction, pinion [mm]",
        "tolerances.thickness_reduction_mm.1" => "tooth-thickness reduction, wheel [mm]",
        "rattle" => "rattle (impacts_back > 0) [0/1]",
        _ => return axis_label(column),
    };
    (named.to_owned(), 1.0)
}

/// [`human_label`] without its unit (for bar labels and titles).
pub(crate) fn human_name(column: &str) -> String {
    let (label, _) = human_label(column);
    match label.rsplit_once(" [") {
        Some((name, _)) => name.to_owned(),
        None => label,
    }
}
