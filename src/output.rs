//! Writing results: the trajectory CSV and the metrics as JSON or a table.

use crate::integrate::TrajectoryPoint;
use crate::metrics::Metrics;
use std::io::Write;

/// The trajectory CSV header, fixed (studies and tools read it).
pub const TRAJECTORY_HEADER: [&str; 10] = [
    "t_s",
    "s_m",
    "ds_m_s",
    "theta1_rad",
    "omega1_rad_s",
    "theta2_rad",
    "omega2_rad_s",
    "force_n",
    "side",
    "pairs",
];

/// Streams trajectory rows to a CSV file as they are produced.
pub struct TrajectoryWriter<W: Write> {
    csv: csv::Writer<W>,
}

impl<W: Write> TrajectoryWriter<W> {
    /// Writes the header.
    pub fn new(inner: W) -> csv::Result<Self> {
        // the header is written by hand so that an empty trajectory has one too
        let mut csv = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(inner);
        csv.write_record(TRAJECTORY_HEADER)?;
        Ok(TrajectoryWriter { csv })
    }

    /// Writes one row (values in Rust's shortest round-trip form).
    pub fn write(&mut self, p: &TrajectoryPoint) -> csv::Result<()> {
        self.csv.serialize(p)
    }

    /// Flushes and returns any error.
    pub fn finish(mut self) -> std::io::Result<()> {
        self.csv.flush()
    }
}

/// Reads a trajectory CSV written by [`TrajectoryWriter`].
pub fn read_trajectory(path: &std::path::Path) -> Result<Vec<TrajectoryPoint>, String> {
    let mut reader =
        csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .iter()
        .map(str::to_owned)
        .collect();
    if header != TRAJECTORY_HEADER {
        return Err(format!(
            "{}: not a gearsim trajectory: columns are {:?}, expected {:?}",
            path.display(),
            header,
            TRAJECTORY_HEADER
        ));
    }
    reader
        .deserialize()
        .enumerate()
        .map(|(i, row)| row.map_err(|e| format!("{}: row {}: {e}", path.display(), i + 2)))
        .collect()
}

/// The metrics as one JSON object with the section-10 names.
pub fn metrics_json(m: &Metrics) -> String {
    serde_json::to_string_pretty(m).expect("metrics serialise")
}

/// The metrics as an aligned two-column table.
pub fn metrics_table(m: &Metrics) -> String {
    let mut rows: Vec<(String, String)> = Metrics::NAMES
        .iter()
        .zip(m.values())
        .map(|(name, value)| {
            let text = if name.starts_with("impacts") {
                format!("{value}")
            } else {
                format!("{value:.6e}")
            };
            (name.to_string(), text)
        })
        .collect();
    rows.push(("status".into(), m.status.name().into()));
    if let Some(t) = m.diverged_at_s {
        rows.push(("diverged_at_s".into(), format!("{t:.6e}")));
    }
    let width = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
    let vwidth = rows.iter().map(|(_, v)| v.len()).max().unwrap_or(0);
    rows.iter()
        .map(|(k, v)| format!("{k:<width$}  {v:>vwidth$}\n"))
        .collect()
}
