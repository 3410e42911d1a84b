//! One trajectory on one sheet: the analogues of Yang and Sun's figures 8-10.

use super::figure::{
    decimate, draw_line, finite_range, padded, rgb, save, short_number, tick_formatter, Figure,
    FONT,
};
use super::{palette, PlotError};
use crate::integrate::TrajectoryPoint;
use crate::model::{DampingMode, MeshStiffnessMode, PairParams, Torque};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Size of the trajectory sheet in pixels (width, height); the PNG has exactly
/// this size, the SVG this view box.
pub const TRAJECTORY_SIZE: (u32, u32) = (1200, 1200);

/// Line points kept per series, about four per pixel column.
const LINE_BUCKETS: usize = 1100;

/// The sheet's title for `params`, e.g.
/// "Z 20/80, m 2 mm, B 50 µm, T1 = 0.1 sin(1000 t) N m, T2 = 0".
pub fn trajectory_title(params: &PairParams) -> String {
    let g = &params.geometry;
    let mut parts = vec![
        format!("Z {}/{}", g.teeth[0], g.teeth[1]),
        format!("m {} mm", short_number(g.module_m * 1e3, 4)),
        format!("B {} µm", short_number(params.backlash_m * 1e6, 4)),
        format!("T1 = {}", torque_text(&params.torque[0])),
        format!("T2 = {}", torque_text(&params.torque[1])),
    ];
    for (i, w) in params.initial_omega_rad_s.iter().enumerate() {
        if *w != 0.0 {
            parts.push(format!("ω{}(0) = {} rad/s", i + 1, short_number(*w, 4)));
        }
    }
    if params.mesh_stiffness == MeshStiffnessMode::Constant {
        parts.push("constant mesh stiffness".into());
    }
    if params.restitution.mode == DampingMode::None {
        parts.push("no damping".into());
    }
    parts.join(", ")
}

/// "0", "10 N m", "0.1 sin(1000 t) N m", "1 - 0.1 sin(1000 t + 0.5) N m".
fn torque_text(t: &Torque<f64>) -> String {
    let mut s = String::new();
    if t.mean != 0.0 {
        s.push_str(&short_number(t.mean, 4));
    }
    if t.amplitude != 0.0 {
        let amp = short_number(t.amplitude.abs(), 4);
        let phase = if t.phase == 0.0 {
            String::new()
        } else if t.phase > 0.0 {
            format!(" + {}", short_number(t.phase, 4))
        } else {
            format!(" - {}", short_number(-t.phase, 4))
        };
        let sine = format!("{amp} sin({} t{phase})", short_number(t.frequency, 4));
        match (s.is_empty(), t.amplitude < 0.0) {
            (true, false) => s = sine,
            (true, true) => s = format!("-{sine}"),
            (false, false) => s = format!("{s} + {sine}"),
            (false, true) => s = format!("{s} - {sine}"),
        }
    }
    if s.is_empty() {
        "0".into()
    } else {
        s + " N m"
    }
}

/// Plots `points` into `out` (`.png` or `.svg`, [`TRAJECTORY_SIZE`]), titled
/// from `params` ([`trajectory_title`]). The backlash band +-B comes from
/// `params`; without them no band is drawn and the title says so.
pub fn trajectory(
    points: &[TrajectoryPoint],
    params: Option<&PairParams>,
    out: &Path,
) -> Result<(), PlotError> {
    let title = match params {
        Some(p) => trajectory_title(p),
        None => "Gear-pair trajectory".to_string(),
    };
    trajectory_with_title(points, params, &title, out)
}

/// [`trajectory`] with the caller's title. Without `params` the title gets
/// " (backlash not given: no ±B band)" appended.
pub fn trajectory_with_title(
    points: &[TrajectoryPoint],
    params: Option<&PairParams>,
    title: &str,
    out: &Path,
) -> Result<(), PlotError> {
    super::figure::format_of(out)?;
    if points.is_empty() {
        return Err(PlotError::NoData("the trajectory has no points".into()));
    }
    let mut pts = points.to_vec();
    if !pts.windows(2).all(|w| w[0].t_s <= w[1].t_s) {
        pts.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    }
    if !pts.iter().any(|p| p.t_s.is_finite()) {
        return Err(PlotError::NoData(
            "no trajectory point has a finite time".into(),
        ));
    }
    let backlash_um = params.map(|p| p.backlash_m * 1e6).filter(|b| b.is_finite());
    let title = match params {
        Some(_) => title.to_string(),
        None => format!("{title} (backlash not given: no ±B band)"),
    };
    let fig = TrajectorySheet::new(&pts, backlash_um, title);
    save(&fig, out, TRAJECTORY_SIZE)
}

/// The sheet's data in display units (ms, µm, N, rad/s).
struct TrajectorySheet {
    title: String,
    t_range: (f64, f64),
    s_um: Vec<(f64, f64)>,
    force_n: Vec<(f64, f64)>,
    omega: [Vec<(f64, f64)>; 2],
    /// Contact intervals (start ms, end ms, side +-1).
    contacts: Vec<(f64, f64, i32)>,
    backlash_um: Option<f64>,
}

impl TrajectorySheet {
    fn new(pts: &[TrajectoryPoint], backlash_um: Option<f64>, title: String) -> Self {
        let series = |f: &dyn Fn(&TrajectoryPoint) -> f64| -> Vec<(f64, f64)> {
            let xy: Vec<(f64, f64)> = pts
                .iter()
                .map(|p| (p.t_s * 1e3, f(p)))
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            decimate(&xy, LINE_BUCKETS)
        };
        let t_range = padded(finite_range(pts.iter().map(|p| p.t_s * 1e3)), 0.0);
        // A sample's side holds until the next sample.
        let mut contacts: Vec<(f64, f64, i32)> = Vec::new();
        for (i, p) in pts.iter().enumerate() {
            let side = p.side.signum();
            let start = p.t_s * 1e3;
            let end = pts.get(i + 1).map_or(start, |q| q.t_s * 1e3);
            if side == 0 || !start.is_finite() || !end.is_finite() {
                continue;
            }
            match contacts.last_mut() {
                Some(last) if last.2 == side && last.1 == start => last.1 = end,
                _ => contacts.push((start, end, side)),
            }
        }
        // Make every interval about two pixels wide at least, so that it shows.
        let min_width = (t_range.1 - t_range.0) / 550.0;
        for c in &mut contacts {
            if c.1 - c.0 < min_width {
                c.1 = c.0 + min_width;
            }
        }
        TrajectorySheet {
            title,
            t_range,
            s_um: series(&|p| p.s_m * 1e6),
            force_n: series(&|p| p.force_n),
            omega: [series(&|p| p.omega1_rad_s), series(&|p| p.omega2_rad_s)],
            contacts,
            backlash_um,
        }
    }
}

/// A legend swatch: a filled box.
fn swatch(c: RGBAColor) -> impl Fn((i32, i32)) -> Rectangle<(i32, i32)> {
    move |(x, y)| Rectangle::new([(x, y - 6), (x + 18, y + 6)], c.filled())
}

/// A legend swatch: a line.
fn line_swatch(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style)
}

impl Figure for TrajectorySheet {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        raster: bool,
    ) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(&self.title, (FONT, 24))?;
        let panels = root.split_evenly((3, 1));
        let (t0, t1) = self.t_range;
        let fx = tick_formatter(t0, t1);
        let label_font = (FONT, 15);
        let desc_font = (FONT, 17);

        // Panel 1: S(t) with the backlash band and contact shading.
        {
            let mut values: Vec<f64> = self.s_um.iter().map(|p| p.1).collect();
            if let Some(b) = self.backlash_um {
                values.extend([b, -b]);
            }
            let (y0, y1) = padded(finite_range(values), 0.08);
            let fy = tick_formatter(y0, y1);
            let mut chart = ChartBuilder::on(&panels[0])
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(85)
                .build_cartesian_2d(t0..t1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc("t [ms]")
                .y_desc("relative displacement S [µm]")
                .x_label_formatter(&fx)
                .y_label_formatter(&fy)
                .label_style(label_font)
                .axis_desc_style(desc_font)
                .light_line_style(RGBColor(235, 235, 235))
                .draw()?;
            for (side, colour, name) in [
                (1, palette::DRIVE, "drive-flank contact"),
                (-1, palette::BACK, "back-flank contact"),
            ] {
                let fill = rgb(colour).mix(0.3);
                let spans: Vec<_> = self.contacts.iter().filter(|c| c.2 == side).collect();
                let label = if spans.is_empty() {
                    format!("{name} (none)")
                } else {
                    name.into()
                };
                chart
                    .draw_series(
                        spans
                            .into_iter()
                            .map(|c| Rectangle::new([(c.0, y1), (c.1, y0)], fill.filled())),
                    )?
                    .label(label)
                    .legend(swatch(fill));
            }
            if let Some(b) = self.backlash_um {
                let style = BLACK.stroke_width(1);
                for level in [b, -b] {
                    let series = chart.draw_series(DashedLineSeries::new(
                        vec![(t0, level), (t1, level)],
                        8,
                        5,
                        style,
                    ))?;
                    if level > 0.0 {
                        series
                            .label(format!("±B = ±{} µm", short_number(b, 4)))
                            .legend(line_swatch(style));
                    }
                }
            }
            let style = rgb(palette::S).stroke_width(2);
            draw_line(&mut chart, &self.s_um, style, raster)?
                .label("S = Rb1 θ1 - Rb2 θ2")
                .legend(line_swatch(style));
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(160, 160, 160))
                .label_font(label_font)
                .draw()?;
        }

        // Panel 2: contact force.
        {
            let (y0, y1) = padded(
                finite_range(self.force_n.iter().map(|p| p.1).chain([0.0])),
                0.08,
            );
            let fy = tick_formatter(y0, y1);
            let mut chart = ChartBuilder::on(&panels[1])
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(85)
                .build_cartesian_2d(t0..t1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc("t [ms]")
                .y_desc("contact force P [N]")
                .x_label_formatter(&fx)
                .y_label_formatter(&fy)
                .label_style(label_font)
                .axis_desc_style(desc_font)
                .light_line_style(RGBColor(235, 235, 235))
                .draw()?;
            draw_line(
                &mut chart,
                &self.force_n,
                rgb(palette::FORCE).stroke_width(2),
                raster,
            )?;
        }

        // Panel 3: both angular velocities.
        {
            let (y0, y1) = padded(
                finite_range(self.omega.iter().flat_map(|s| s.iter().map(|p| p.1))),
                0.08,
            );
            let fy = tick_formatter(y0, y1);
            let mut chart = ChartBuilder::on(&panels[2])
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(85)
                .build_cartesian_2d(t0..t1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc("t [ms]")
                .y_desc("angular velocity ω [rad/s]")
                .x_label_formatter(&fx)
                .y_label_formatter(&fy)
                .label_style(label_font)
                .axis_desc_style(desc_font)
                .light_line_style(RGBColor(235, 235, 235))
                .draw()?;
            for (i, colour) in [palette::OMEGA1, palette::OMEGA2].into_iter().enumerate() {
                let style = rgb(colour).stroke_width(2);
                draw_line(&mut chart, &self.omega[i], style, raster)?
                    .label(format!("ω{} (gear {})", i + 1, i + 1))
                    .legend(line_swatch(style));
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(160, 160, 160))
                .label_font(label_font)
                .draw()?;
        }
        Ok(())
    }
}
