//! The WGSL source of the kernel and its f64 variant.

use super::Precision;

/// shaders/gearsim.wgsl as written (the f32 kernel).
pub const SOURCE: &str = include_str!("../../shaders/gearsim.wgsl");

/// The line that sets the working precision; the f64 kernel replaces it.
pub const PRECISION_LINE: &str = "alias real = f32;";

/// The kernel's source in `precision`: the f64 one is the same text with
/// [`PRECISION_LINE`] turned into `alias real = f64;` (naga 30 needs no
/// `enable` directive for f64, only the device feature SHADER_F64).
pub fn source(precision: Precision) -> String {
    let lines = SOURCE
        .lines()
        .filter(|l| l.trim() == PRECISION_LINE)
        .count();
    assert_eq!(
        lines, 1,
        "shaders/gearsim.wgsl must have the line `{PRECISION_LINE}` once"
    );
    let real = match precision {
        Precision::F32 => return SOURCE.to_string(),
        Precision::F64 => "alias real = f64;",
    };
    let mut out = String::with_capacity(SOURCE.len());
    for line in SOURCE.split_inclusive('\n') {
        if line.trim() == PRECISION_LINE {
            out.push_str(real);
            out.push('\n');
        } else {
            out.push_str(line);
        }
    }
    out
}
