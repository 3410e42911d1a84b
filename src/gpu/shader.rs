//! The WGSL source of the kernel, in a precision and with a phase table
//! that fits the adapter.

use super::Precision;

/// shaders/gearsim.wgsl as written (the f32 kernel, the longest phase table).
pub const SOURCE: &str = include_str!("../../shaders/gearsim.wgsl");

/// The line that sets the working precision; the f64 kernel replaces it.
pub const PRECISION_LINE: &str = "alias real = f32;";

/// The line that sets the phase table's length in vec4
/// ([`super::PHASE_TABLE_VEC4S`]); a shorter table replaces it.
pub const PHASE_TABLE_LINE: &str = "const PHASE_TABLE_VEC4S: u32 = 2048u;";

/// The kernel's source in `precision` with a phase table of
/// `phase_table_vec4s` vec4: the same text with [`PRECISION_LINE`] turned
/// into `alias real = f64;` for f64 (naga 30 needs no `enable` directive for
/// f64, only the device feature SHADER_F64) and [`PHASE_TABLE_LINE`]'s
/// length replaced.
pub fn source(precision: Precision, phase_table_vec4s: u32) -> String {
    let real = match precision {
        Precision::F32 => PRECISION_LINE.to_string(),
        Precision::F64 => "alias real = f64;".to_string(),
    };
    let table = format!("const PHASE_TABLE_VEC4S: u32 = {phase_table_vec4s}u;");
    let replacements = [(PRECISION_LINE, real), (PHASE_TABLE_LINE, table)];
    for (line, _) in &replacements {
        let found = SOURCE.lines().filter(|l| l.trim() == *line).count();
        assert_eq!(
            found, 1,
            "shaders/gearsim.wgsl must have the line `{line}` once"
        );
    }
    let mut out = String::with_capacity(SOURCE.len());
    for line in SOURCE.split_inclusive('\n') {
        match replacements.iter().find(|(l, _)| line.trim() == *l) {
            Some((_, new)) => {
                out.push_str(new);
                out.push('\n');
            }
            None => out.push_str(line),
        }
    }
    out
}
