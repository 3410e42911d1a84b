//! The sensitivity and operating-map figures: `gearsim::plot::design_figures`
//! (also part of `gearsim plot study`) draws the README's figures from the
//! design files kept in docs/figures/{sensitivity,rattle_map}/data, each
//! compared with the committed image (same size, all but a sliver of
//! pixels identical), and a study without design files draws none.

use crate::readme_figures::{assert_fresh, repo};
use gearsim::plot::StudyFigure;
use std::path::Path;

/// [`assert_fresh`], and the figure is not blank: a figure of bars or cells
/// has many colours.
fn assert_fresh_and_colourful(committed: &Path, regenerated: &Path, regenerate_with: &str) {
    assert_fresh(committed, regenerated, regenerate_with);
    let new = image::open(regenerated).unwrap().to_rgb8();
    let mut colours: Vec<[u8; 3]> = new.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(
        colours.len() > 20,
        "{} has {} colours",
        regenerated.display(),
        colours.len()
    );
}

/// The design figures of the study data in `data` (under the repository),
/// drawn into a new directory, with the notes.
fn design_figures(data: &str) -> (tempfile::TempDir, Vec<StudyFigure>, Vec<String>) {
    let out = tempfile::tempdir().unwrap();
    let (figures, notes) =
        gearsim::plot::design_figures(&repo(data), out.path(), &Default::default()).unwrap();
    (out, figures, notes)
}

#[test]
fn the_readme_sensitivity_figure_is_fresh() {
    let (out, figures, notes) = design_figures("docs/figures/sensitivity/data");
    // The overview and one figure per output with indices (11 metrics and rattle).
    assert_eq!(figures.len(), 13, "{notes:?}");
    let command = "cargo run --release -- ensemble configs/tolerance_sobol.toml --out out/tolerance_sobol && \
                   cargo run --release -- plot study out/tolerance_sobol --out out/tolerance_sobol/plots \
                   (then copy sensitivity.json, sensitivity.csv to docs/figures/sensitivity/data and sobol_overview.png to docs/figures/sensitivity)";
    assert_fresh_and_colourful(
        &repo("docs/figures/sensitivity/sobol_overview.png"),
        &out.path().join("sobol_overview.png"),
        command,
    );
}

#[test]
fn the_readme_operating_maps_are_fresh() {
    let (out, figures, _) = design_figures("docs/figures/rattle_map/data");
    let names: Vec<&str> = figures.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "map_rattle_probability",
            "map_max_force_n",
            "map_impacts_back",
            "map_dte_rms_m"
        ]
    );
    let command = "cargo run --release -- ensemble configs/rattle_map.toml --out out/rattle_map && \
                   cargo run --release -- plot study out/rattle_map --out out/rattle_map/plots \
                   (then copy cells.json to docs/figures/rattle_map/data and map_rattle_probability.png, map_max_force_n.png to docs/figures/rattle_map)";
    for name in ["map_rattle_probability", "map_max_force_n"] {
        assert_fresh_and_colourful(
            &repo(&format!("docs/figures/rattle_map/{name}.png")),
            &out.path().join(format!("{name}.png")),
            command,
        );
    }
}

#[test]
fn a_study_without_design_files_has_no_design_figures() {
    let (_out, figures, notes) = design_figures("docs/figures/study/data");
    assert!(
        figures.is_empty() && notes.is_empty(),
        "{figures:?} {notes:?}"
    );
}
