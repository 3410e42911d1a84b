//! The sensitivity and operating-map figures: `gearsim::plot::design_figures`
//! (also part of `gearsim plot study`) draws the README's figures from the
//! design files kept in docs/figures/{sensitivity,rattle_map}/data, each
//! compared with the committed image (same size, all but a sliver of
//! pixels identical), and a study without design files draws none.

use std::path::{Path, PathBuf};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn assert_fresh(committed: &Path, regenerated: &Path, regenerate_with: &str) {
    let old = image::open(committed)
        .unwrap_or_else(|e| panic!("{}: {e}", committed.display()))
        .to_rgb8();
    let new = image::open(regenerated).unwrap().to_rgb8();
    assert_eq!(
        old.dimensions(),
        new.dimensions(),
        "{} changed size; regenerate it with: {regenerate_with}",
        committed.display()
    );
    let differ = old
        .pixels()
        .zip(new.pixels())
        .filter(|(p, q)| p != q)
        .count();
    let share = differ as f64 / (old.width() * old.height()) as f64;
    assert!(
        share < 0.005,
        "{} is stale ({:.2} % of pixels differ); regenerate it with: {regenerate_with}",
        committed.display(),
        share * 100.0
    );
    // Not blank: a figure of bars or cells has many colours.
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

#[test]
fn the_readme_sensitivity_figure_is_fresh() {
    let out = tempfile::tempdir().unwrap();
    let (figures, notes) = gearsim::plot::design_figures(
        &repo("docs/figures/sensitivity/data"),
        out.path(),
        &Default::default(),
    )
    .unwrap();
    // The overview and one figure per output with indices (11 metrics and rattle).
    assert_eq!(figures.len(), 13, "{notes:?}");
    let command = "cargo run --release -- ensemble configs/tolerance_sobol.toml --out out/tolerance_sobol && \
                   cargo run --release -- plot study out/tolerance_sobol --out out/tolerance_sobol/plots \
                   (then copy sensitivity.json, sensitivity.csv to docs/figures/sensitivity/data and sobol_overview.png to docs/figures/sensitivity)";
    assert_fresh(
        &repo("docs/figures/sensitivity/sobol_overview.png"),
        &out.path().join("sobol_overview.png"),
        command,
    );
}

#[test]
fn the_readme_operating_maps_are_fresh() {
    let out = tempfile::tempdir().unwrap();
    let (figures, _) = gearsim::plot::design_figures(
        &repo("docs/figures/rattle_map/data"),
        out.path(),
        &Default::default(),
    )
    .unwrap();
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
        assert_fresh(
            &repo(&format!("docs/figures/rattle_map/{name}.png")),
            &out.path().join(format!("{name}.png")),
            command,
        );
    }
}

#[test]
fn a_study_without_design_files_has_no_design_figures() {
    let out = tempfile::tempdir().unwrap();
    let (figures, notes) = gearsim::plot::design_figures(
        &repo("docs/figures/study/data"),
        out.path(),
        &Default::default(),
    )
    .unwrap();
    assert!(
        figures.is_empty() && notes.is_empty(),
        "{figures:?} {notes:?}"
    );
}
