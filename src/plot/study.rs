//! Plots of a study directory written by `gearsim ensemble`.

use super::figure::{draw_line, padded, rgb, save, tick_formatter, Figure, FONT};
use super::stats::{equal_count_bins, proportion_bins, Bin, ProportionBin};
use super::{palette, PlotError};
use plotters::coord::Shift;
use plotters::prelude::*;
use rayon::prelude::*;
use std::collections::{BTreeMap, HashSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Size of every study figure in pixels (width, height).
pub const STUDY_SIZE: (u32, u32) = (960, 640);

/// Equal-count bins of the binned statistics.
const BINS: usize = 20;

/// The column that holds the member's backlash [m].
const BACKLASH: &str = "backlash_m";

/// One figure written by [`study`], as PNG and SVG.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyFigure {
    /// File stem, e.g. `scatter_max_force_n_vs_backlash_m`.
    pub name: String,
    /// The figure's title.
    pub title: String,
    /// The PNG file.
    pub png: PathBuf,
    /// The SVG file.
    pub svg: PathBuf,
}

/// What [`study`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyPlots {
    /// `index.html`, which shows every figure and the summary table.
    pub index_html: PathBuf,
    /// The figures, in the order the index shows them: the rattle
    /// probability, the histograms, then the scatter plots.
    pub figures: Vec<StudyFigure>,
    /// Plots that were not drawn, and why (also listed in the index).
    pub notes: Vec<String>,
    /// Members in members.csv.
    pub members: usize,
    /// Members with status ok, the ones the statistics use.
    pub ok_members: usize,
}

impl StudyPlots {
    /// Every file written: each figure's PNG and SVG, then index.html.
    pub fn files(&self) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = self
            .figures
            .iter()
            .flat_map(|f| [f.png.clone(), f.svg.clone()])
            .collect();
        v.push(self.index_html.clone());
        v
    }
}

/// Replaces every character that is not an ASCII letter or digit by `_`.
pub(crate) fn sanitize(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// How a column is shown on an axis: its label and the factor from the file's
/// unit to the displayed one (metres are shown in µm).
pub(crate) fn axis_label(column: &str) -> (String, f64) {
    if column == BACKLASH {
        return ("backlash B [µm]".into(), 1e6);
    }
    let units: [(&str, &str, f64); 6] = [
        ("_m_s", "m/s", 1.0),
        ("_m", "µm", 1e6),
        ("_n", "N", 1.0),
        ("_j", "J", 1.0),
        ("_mm", "mm", 1.0),
        ("_nm", "N m", 1.0),
    ];
    for (suffix, unit, scale) in units {
        if column.ends_with(suffix) {
            return (format!("{column} [{unit}]"), scale);
        }
    }
    if column.ends_with("_fraction") {
        return (format!("{column} [-]"), 1.0);
    }
    (column.to_string(), 1.0)
}

/// "1 ok member", "12 ok members".
fn members_text(n: usize) -> String {
    format!("{n} ok member{}", if n == 1 { "" } else { "s" })
}

/// members.csv, split into its parts; only ok members' values are kept.
struct Members {
    /// Varied parameters (config keys), in file order.
    params: Vec<String>,
    /// Metric columns, in file order.
    metrics: Vec<String>,
    /// Per ok member: param values (NaN where empty or unparsable).
    param_values: Vec<Vec<f64>>,
    /// Per ok member: backlash [m].
    backlash: Vec<f64>,
    /// Per ok member: metric values.
    metric_values: Vec<Vec<f64>>,
    /// Members per status.
    status_counts: BTreeMap<String, usize>,
    total: usize,
}

impl Members {
    fn read(path: &Path) -> Result<Members, PlotError> {
        let file = std::fs::File::open(path).map_err(|source| PlotError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut reader = csv::ReaderBuilder::new()
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(file);
        let bad = |e: csv::Error| PlotError::Input(format!("{}: {e}", path.display()));
        let header: Vec<String> = reader
            .headers()
            .map_err(bad)?
            .iter()
            .map(str::to_string)
            .collect();
        let find = |name: &str| header.iter().position(|h| h == name);
        let missing =
            |name: &str| PlotError::Input(format!("{}: no column named {name:?}", path.display()));
        let status_col = find("status").ok_or_else(|| missing("status"))?;
        let backlash_col = find(BACKLASH).ok_or_else(|| missing(BACKLASH))?;
        let first_param = find("member").map_or(0, |m| m + 1);
        let param_cols: Vec<usize> = (first_param..backlash_col).collect();
        let metric_cols: Vec<usize> = (backlash_col + 1..header.len())
            .filter(|&i| i != status_col && header[i] != "diverged_at_s" && header[i] != "member")
            .collect();
        let mut m = Members {
            params: param_cols.iter().map(|&i| header[i].clone()).collect(),
            metrics: metric_cols.iter().map(|&i| header[i].clone()).collect(),
            param_values: Vec::new(),
            backlash: Vec::new(),
            metric_values: Vec::new(),
            status_counts: BTreeMap::new(),
            total: 0,
        };
        let num = |r: &csv::StringRecord, i: usize| -> f64 {
            r.get(i)
                .and_then(|s| s.parse::<f64>().ok())
                .unwrap_or(f64::NAN)
        };
        for record in reader.records() {
            let r = record.map_err(bad)?;
            if r.iter().all(|f| f.is_empty()) {
                continue;
            }
            m.total += 1;
            let status = r.get(status_col).unwrap_or("").to_string();
            let ok = status == "ok";
            *m.status_counts
                .entry(if status.is_empty() {
                    "(none)".into()
                } else {
                    status
                })
                .or_default() += 1;
            if !ok {
                continue;
            }
            m.param_values
                .push(param_cols.iter().map(|&i| num(&r, i)).collect());
            m.backlash.push(num(&r, backlash_col));
            m.metric_values
                .push(metric_cols.iter().map(|&i| num(&r, i)).collect());
        }
        Ok(m)
    }

    fn ok(&self) -> usize {
        self.backlash.len()
    }

    fn status_text(&self) -> String {
        let parts: Vec<String> = self
            .status_counts
            .iter()
            .map(|(s, n)| format!("{n} {s}"))
            .collect();
        format!(
            "{} members: {}",
            self.total,
            if parts.is_empty() {
                "none".into()
            } else {
                parts.join(", ")
            }
        )
    }

    /// Column `x` (a parameter or backlash_m) of the ok members.
    fn x_values(&self, x: &XVar) -> Vec<f64> {
        match x {
            XVar::Backlash => self.backlash.clone(),
            XVar::Param(i) => self.param_values.iter().map(|r| r[*i]).collect(),
        }
    }

    fn metric(&self, i: usize) -> Vec<f64> {
        self.metric_values.iter().map(|r| r[i]).collect()
    }
}

#[derive(Clone, Copy, Debug)]
enum XVar {
    Param(usize),
    Backlash,
}

/// A histogram of one metric over the ok members.
struct Histogram {
    title: String,
    x_label: String,
    /// Bars: (left, right, count), in display units.
    bars: Vec<(f64, f64, usize)>,
    n: usize,
    /// One bar per integer value: x ticks only at integers.
    integral: bool,
}

impl Histogram {
    fn new(title: String, x_label: String, values: &[f64]) -> Self {
        let v: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let n = v.len();
        let (lo, hi) = super::figure::finite_range(v.iter().copied()).unwrap_or((0.0, 1.0));
        let integral = v.iter().all(|x| x.fract() == 0.0) && hi - lo <= 60.0;
        let (start, width, count) = if integral {
            // one bar per integer value
            (lo - 0.5, 1.0, (hi - lo) as usize + 1)
        } else if hi > lo {
            let k = ((n as f64).sqrt().ceil() as usize).clamp(5, 40);
            (lo, (hi - lo) / k as f64, k)
        } else {
            let (a, b) = padded(Some((lo, hi)), 0.0);
            (a, b - a, 1)
        };
        let mut counts = vec![0usize; count];
        for x in &v {
            let i = (((x - start) / width).floor().max(0.0) as usize).min(count - 1);
            counts[i] += 1;
        }
        let bars = counts
            .into_iter()
            .enumerate()
            .map(|(i, c)| (start + i as f64 * width, start + (i + 1) as f64 * width, c))
            .collect();
        Histogram {
            title,
            x_label,
            bars,
            n,
            integral,
        }
    }
}

impl Figure for Histogram {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        _raster: bool,
    ) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        let first = self.bars.first().map_or(0.0, |b| b.0);
        let last = self.bars.last().map_or(1.0, |b| b.1);
        let (x0, x1) = padded(Some((first, last)), 0.03);
        let top = self.bars.iter().map(|b| b.2).max().unwrap_or(0).max(1) as f64;
        let fx = tick_formatter(x0, x1);
        // Counts (and integral values) are labelled at whole numbers only.
        let whole = |v: &f64| {
            if (v - v.round()).abs() <= 1e-9 * v.abs().max(1.0) {
                format!("{}", v.round() + 0.0)
            } else {
                String::new()
            }
        };
        let fx: &dyn Fn(&f64) -> String = if self.integral { &whole } else { &fx };
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FONT, 22))
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, 0.0..top * 1.08)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc("members")
            .x_label_formatter(fx)
            .y_label_formatter(&whole)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let fill = rgb(palette::MEMBERS).mix(0.75);
        chart
            .draw_series(
                self.bars
                    .iter()
                    .filter(|b| b.2 > 0)
                    .map(|b| Rectangle::new([(b.0, b.2 as f64), (b.1, 0.0)], fill.filled())),
            )?
            .label(format!("ok members (n = {})", self.n))
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 18, y + 6)], fill.filled()));
        chart.draw_series(self.bars.iter().filter(|b| b.2 > 0).map(|b| {
            Rectangle::new(
                [(b.0, b.2 as f64), (b.1, 0.0)],
                rgb(palette::MEMBERS).stroke_width(1),
            )
        }))?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, 15))
            .draw()?;
        Ok(())
    }
}

/// One metric against one variable: members, binned mean and 5-95 % band.
struct Scatter {
    title: String,
    x_label: String,
    y_label: String,
    points: Vec<(f64, f64)>,
    bins: Vec<Bin>,
}

impl Figure for Scatter {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        raster: bool,
    ) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        let (x0, x1) = padded(
            super::figure::finite_range(self.points.iter().map(|p| p.0)),
            0.04,
        );
        let (y0, y1) = padded(
            super::figure::finite_range(self.points.iter().map(|p| p.1)),
            0.06,
        );
        let (fx, fy) = (tick_formatter(x0, x1), tick_formatter(y0, y1));
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FONT, 22))
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let band = rgb(palette::BINNED).mix(0.2);
        let mut outline: Vec<(f64, f64)> = self.bins.iter().map(|b| (b.x_mean, b.y_q95)).collect();
        outline.extend(self.bins.iter().rev().map(|b| (b.x_mean, b.y_q05)));
        chart
            .draw_series(std::iter::once(Polygon::new(outline, band.filled())))?
            .label(format!(
                "5-95 % band ({} equal-count bins)",
                self.bins.len()
            ))
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 18, y + 6)], band.filled()));
        let dot = rgb(palette::MEMBERS).mix(0.55);
        chart
            .draw_series(self.points.iter().map(|&p| Circle::new(p, 3, dot.filled())))?
            .label(format!("ok members (n = {})", self.points.len()))
            .legend(move |(x, y)| Circle::new((x + 9, y), 4, dot.filled()));
        let line = rgb(palette::BINNED).stroke_width(2);
        let mean: Vec<(f64, f64)> = self.bins.iter().map(|b| (b.x_mean, b.y_mean)).collect();
        draw_line(&mut chart, &mean, line, raster)?
            .label("binned mean")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], line));
        chart.draw_series(
            self.bins
                .iter()
                .map(|b| Circle::new((b.x_mean, b.y_mean), 3, rgb(palette::BINNED).filled())),
        )?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, 15))
            .draw()?;
        Ok(())
    }
}

/// Rattle probability against backlash with its Wilson band.
struct Rattle {
    title: String,
    x_label: String,
    bins: Vec<ProportionBin>,
    n: usize,
    rattling: usize,
}

impl Figure for Rattle {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        raster: bool,
    ) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        let (x0, x1) = padded(
            super::figure::finite_range(self.bins.iter().map(|b| b.x_mean)),
            0.05,
        );
        let (y0, y1) = (-0.02, 1.12);
        let (fx, fy) = (tick_formatter(x0, x1), tick_formatter(0.0, 1.0));
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FONT, 22))
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc("rattle probability P(impacts_back > 0)")
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let band = rgb(palette::BINNED).mix(0.2);
        let mut outline: Vec<(f64, f64)> =
            self.bins.iter().map(|b| (b.x_mean, b.wilson95.1)).collect();
        outline.extend(self.bins.iter().rev().map(|b| (b.x_mean, b.wilson95.0)));
        chart
            .draw_series(std::iter::once(Polygon::new(outline, band.filled())))?
            .label("95 % Wilson interval")
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 18, y + 6)], band.filled()));
        let line = rgb(palette::BINNED).stroke_width(2);
        let share: Vec<(f64, f64)> = self.bins.iter().map(|b| (b.x_mean, b.share)).collect();
        draw_line(&mut chart, &share, line, raster)?
            .label(format!(
                "share rattling, {} equal-count bins ({} of {} ok members)",
                self.bins.len(),
                self.rattling,
                self.n
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], line));
        chart.draw_series(
            self.bins
                .iter()
                .map(|b| Circle::new((b.x_mean, b.share), 4, rgb(palette::BINNED).filled())),
        )?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, 15))
            .draw()?;
        Ok(())
    }
}

/// Where a figure goes in the index.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Group {
    Rattle,
    Hist,
    /// Against the variable with this index in the list of x variables.
    Against(usize),
    /// Sobol indices and operating maps (plot/sensitivity.rs, plot/grid.rs).
    Design,
}

enum Job {
    Hist(Histogram),
    Scatter(Scatter),
    Rattle(Rattle),
}

impl Job {
    fn title(&self) -> &str {
        match self {
            Job::Hist(h) => &h.title,
            Job::Scatter(s) => &s.title,
            Job::Rattle(r) => &r.title,
        }
    }

    fn save(&self, path: &Path) -> Result<(), PlotError> {
        match self {
            Job::Hist(f) => save(f, path, STUDY_SIZE),
            Job::Scatter(f) => save(f, path, STUDY_SIZE),
            Job::Rattle(f) => save(f, path, STUDY_SIZE),
        }
    }
}

/// Plots the study in `dir` (its `members.csv` and `summary.csv`) into
/// `out_dir` (created if needed), each figure as PNG and SVG, and writes
/// `out_dir/index.html` showing them with the summary table.
///
/// Files: `hist_<metric>`, `scatter_<metric>_vs_<variable>` for every varied
/// parameter and for `backlash_m`, and `rattle_vs_backlash_m`, with names
/// sanitised (every character but ASCII letters and digits becomes `_`).
/// Only members with status `ok` enter the statistics; a study without any is
/// refused with [`PlotError::NoData`].
pub fn study(dir: &Path, out_dir: &Path) -> Result<StudyPlots, PlotError> {
    let members_path = dir.join("members.csv");
    let members = Members::read(&members_path)?;
    if members.total == 0 {
        return Err(PlotError::NoData(format!(
            "{} has no members",
            members_path.display()
        )));
    }
    if members.ok() == 0 {
        return Err(PlotError::NoData(format!(
            "no member of {} has status ok ({}): there are no statistics to plot",
            members_path.display(),
            members.status_text()
        )));
    }
    std::fs::create_dir_all(out_dir).map_err(|source| PlotError::Io {
        path: out_dir.to_path_buf(),
        source,
    })?;

    let mut notes = Vec::new();
    let mut jobs: Vec<(String, Group, Job)> = Vec::new();
    let mut used = HashSet::new();
    let mut name = |stem: String| -> String {
        let base = sanitize(&stem);
        let mut candidate = base.clone();
        let mut k = 2;
        while !used.insert(candidate.clone()) {
            candidate = format!("{base}_{k}");
            k += 1;
        }
        candidate
    };

    // Rattle probability against backlash.
    let (backlash_label, backlash_scale) = axis_label(BACKLASH);
    match members.metrics.iter().position(|m| m == "impacts_back") {
        None => notes.push("rattle probability: members.csv has no impacts_back column".into()),
        Some(i) => {
            let flags: Vec<(f64, bool)> = members
                .backlash
                .iter()
                .zip(members.metric(i))
                .filter(|(b, v)| b.is_finite() && v.is_finite())
                .map(|(b, v)| (b * backlash_scale, v > 0.0))
                .collect();
            if flags.is_empty() {
                notes.push(
                    "rattle probability: no ok member has both backlash_m and impacts_back".into(),
                );
            } else {
                let rattling = flags.iter().filter(|f| f.1).count();
                let bins = proportion_bins(&flags, BINS);
                jobs.push((
                    name(format!("rattle_vs_{BACKLASH}")),
                    Group::Rattle,
                    Job::Rattle(Rattle {
                        title: "Rattle probability against backlash".into(),
                        x_label: backlash_label.clone(),
                        n: flags.len(),
                        rattling,
                        bins,
                    }),
                ));
            }
        }
    }

    // Histograms.
    for (i, metric) in members.metrics.iter().enumerate() {
        let (label, scale) = axis_label(metric);
        let values: Vec<f64> = members
            .metric(i)
            .into_iter()
            .filter(|v| v.is_finite())
            .map(|v| v * scale)
            .collect();
        if values.is_empty() {
            notes.push(format!("histogram of {metric}: no ok member has a value"));
            continue;
        }
        let title = format!("Distribution of {metric} ({})", members_text(values.len()));
        jobs.push((
            name(format!("hist_{metric}")),
            Group::Hist,
            Job::Hist(Histogram::new(title, label, &values)),
        ));
    }

    // Each metric against each varied parameter and against backlash.
    let mut xvars: Vec<(String, XVar)> = members
        .params
        .iter()
        .enumerate()
        .map(|(i, p)| (p.clone(), XVar::Param(i)))
        .collect();
    xvars.push((BACKLASH.to_string(), XVar::Backlash));
    for (xi, (xname, xvar)) in xvars.iter().enumerate() {
        let (x_label, x_scale) = axis_label(xname);
        let xs = members.x_values(xvar);
        for (i, metric) in members.metrics.iter().enumerate() {
            let (y_label, y_scale) = axis_label(metric);
            let points: Vec<(f64, f64)> = xs
                .iter()
                .zip(members.metric(i))
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(x, y)| (x * x_scale, y * y_scale))
                .collect();
            if points.is_empty() {
                notes.push(format!(
                    "{metric} against {xname}: no ok member has both values"
                ));
                continue;
            }
            let bins = equal_count_bins(&points, BINS);
            jobs.push((
                name(format!("scatter_{metric}_vs_{xname}")),
                Group::Against(xi),
                Job::Scatter(Scatter {
                    title: format!("{metric} against {xname}"),
                    x_label: x_label.clone(),
                    y_label,
                    points,
                    bins,
                }),
            ));
        }
    }

    let figures: Vec<(StudyFigure, Group)> = jobs
        .par_iter()
        .map(|(stem, group, job)| {
            let png = out_dir.join(format!("{stem}.png"));
            let svg = out_dir.join(format!("{stem}.svg"));
            job.save(&png)?;
            job.save(&svg)?;
            Ok((
                StudyFigure {
                    name: stem.clone(),
                    title: job.title().to_string(),
                    png,
                    svg,
                },
                *group,
            ))
        })
        .collect::<Result<_, PlotError>>()?;

    let mut figures = figures;
    let design = super::sensitivity::figures(dir, out_dir, &mut notes)?
        .into_iter()
        .chain(super::grid::figures(dir, out_dir, &mut notes)?);
    figures.extend(design.map(|f| (f, Group::Design)));
    let summary = summary_table(&dir.join("summary.csv"));
    let html = index_html(dir, &members, &figures, &xvars, summary, &notes);
    let index_html = out_dir.join("index.html");
    std::fs::write(&index_html, html).map_err(|source| PlotError::Io {
        path: index_html.clone(),
        source,
    })?;
    let figures = figures.into_iter().map(|(f, _)| f).collect();
    Ok(StudyPlots {
        index_html,
        figures,
        notes,
        members: members.total,
        ok_members: members.ok(),
    })
}

fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// summary.csv as an HTML table (first row the header), or a paragraph that
/// says why there is none.
fn summary_table(path: &Path) -> String {
    let file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) => {
            return format!(
                "<p class=\"note\">No summary table: {}: {}</p>\n",
                escape(&path.display().to_string()),
                escape(&e.to_string())
            )
        }
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(file);
    let mut rows: Vec<Vec<String>> = Vec::new();
    for r in reader.records() {
        match r {
            Ok(r) => rows.push(r.iter().map(str::to_string).collect()),
            Err(e) => {
                return format!(
                    "<p class=\"note\">No summary table: {}: {}</p>\n",
                    escape(&path.display().to_string()),
                    escape(&e.to_string())
                )
            }
        }
    }
    let Some((head, body)) = rows.split_first() else {
        return "<p class=\"note\">summary.csv is empty.</p>\n".into();
    };
    let mut s = String::from("<table class=\"summary\">\n<thead><tr>");
    for h in head {
        let _ = write!(s, "<th>{}</th>", escape(h));
    }
    s.push_str("</tr></thead>\n<tbody>\n");
    // gearsim's summary.csv also holds the sensitivity curves, one row per
    // bin: they are the binned lines of the scatter plots, so the table
    // keeps the member counts, metric statistics and rattle rows.
    let section = head.iter().position(|h| h == "section");
    let mut omitted = 0;
    for row in body {
        if section
            .and_then(|i| row.get(i))
            .is_some_and(|v| v == "sensitivity")
        {
            omitted += 1;
            continue;
        }
        s.push_str("<tr>");
        for (j, v) in row.iter().enumerate() {
            let tag = if j == 0 { "th" } else { "td" };
            let _ = write!(s, "<{tag}>{}</{tag}>", escape(v));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody>\n</table>\n");
    if omitted > 0 {
        let _ = writeln!(
            s,
            "<p class=\"note\">{omitted} sensitivity rows (metric means in bins of each parameter) are in summary.csv and drawn as the binned lines below.</p>"
        );
    }
    s
}

fn figure_html(s: &mut String, f: &StudyFigure) {
    let file = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let (png, svg) = (escape(&file(&f.png)), escape(&file(&f.svg)));
    let _ = writeln!(
        s,
        "<figure><a href=\"{svg}\"><img src=\"{png}\" alt=\"{title}\" width=\"{w}\" height=\"{h}\"></a>\
         <figcaption>{title} (<a href=\"{png}\">PNG</a>, <a href=\"{svg}\">SVG</a>)</figcaption></figure>",
        title = escape(&f.title),
        w = STUDY_SIZE.0 / 2,
        h = STUDY_SIZE.1 / 2,
    );
}

fn index_html(
    dir: &Path,
    members: &Members,
    figures: &[(StudyFigure, Group)],
    xvars: &[(String, XVar)],
    summary: String,
    notes: &[String],
) -> String {
    let name = escape(&dir.display().to_string());
    let mut s = String::new();
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>gearsim study {name}</title>\n\
         <style>\nbody {{ font-family: sans-serif; margin: 1.5em; }}\n\
         table.summary {{ border-collapse: collapse; }}\n\
         table.summary th, table.summary td {{ border: 1px solid #bbb; padding: 0.2em 0.6em; text-align: right; }}\n\
         table.summary thead th {{ background: #eee; }}\n\
         figure {{ display: inline-block; margin: 0.4em; vertical-align: top; }}\n\
         figcaption {{ font-size: 0.9em; max-width: {w}px; }}\n.note {{ color: #a40; }}\n</style>\n</head>\n<body>\n\
         <h1>gearsim study {name}</h1>\n<p>{status}. Statistics and plots use the {ok} members with status ok.</p>\n",
        w = STUDY_SIZE.0 / 2,
        status = escape(&members.status_text()),
        ok = members.ok(),
    );
    s.push_str("<h2>Summary</h2>\n");
    s.push_str(&summary);
    let mut section = |heading: String, group: Group| {
        let chosen: Vec<&StudyFigure> = figures
            .iter()
            .filter(|(_, g)| *g == group)
            .map(|(f, _)| f)
            .collect();
        if !chosen.is_empty() {
            let _ = writeln!(s, "<h2>{}</h2>", escape(&heading));
            for f in chosen {
                figure_html(&mut s, f);
            }
        }
    };
    section("Sensitivity and operating maps".into(), Group::Design);
    section("Rattle probability".into(), Group::Rattle);
    section("Distributions of the metrics".into(), Group::Hist);
    for (i, (xname, _)) in xvars.iter().enumerate() {
        section(format!("Metrics against {xname}"), Group::Against(i));
    }
    if !notes.is_empty() {
        s.push_str("<h2>Not plotted</h2>\n<ul>\n");
        for n in notes {
            let _ = writeln!(s, "<li class=\"note\">{}</li>", escape(n));
        }
        s.push_str("</ul>\n");
    }
    s.push_str("</body>\n</html>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_sanitized() {
        assert_eq!(
            sanitize("load.torque1_nm.amplitude"),
            "load_torque1_nm_amplitude"
        );
        assert_eq!(sanitize("a b/c"), "a_b_c");
    }

    #[test]
    fn labels() {
        assert_eq!(
            axis_label("max_penetration_m"),
            ("max_penetration_m [µm]".into(), 1e6)
        );
        assert_eq!(
            axis_label("max_impact_velocity_m_s").0,
            "max_impact_velocity_m_s [m/s]"
        );
        assert_eq!(axis_label("backlash_m").1, 1e6);
        assert_eq!(
            axis_label("contact.backlash_mm"),
            ("contact.backlash_mm [mm]".into(), 1.0)
        );
        assert_eq!(axis_label("impacts_back"), ("impacts_back".into(), 1.0));
    }

    #[test]
    fn html_escapes() {
        assert_eq!(escape("<a & \"b\">"), "&lt;a &amp; &quot;b&quot;&gt;");
    }
}
