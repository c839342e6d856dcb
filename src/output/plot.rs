//! PNG line plots of result curves (power, mass flow, size distributions), so a run folder can
//! be read without a plotting tool. Text uses the bundled DejaVu font.

use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

pub struct Series<'a> {
    pub label: &'a str,
    pub points: Vec<(f64, f64)>,
}

pub struct Axes<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub log_x: bool,
}

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    });
}

const COLOURS: [RGBColor; 6] = [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(255, 127, 14), RGBColor(148, 103, 189), RGBColor(23, 190, 207)];

/// Draws the series as lines with markers into a 900×600 PNG.
pub fn line_plot(path: &Path, axes: &Axes, series: &[Series]) -> anyhow::Result<()> {
    register_font();
    let (w, h) = (900u32, 600u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let pts = series.iter().flat_map(|s| s.points.iter()).filter(|p| p.0.is_finite() && p.1.is_finite() && (!axes.log_x || p.0 > 0.0));
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in pts {
            x0 = x0.min(p.0);
            x1 = x1.max(p.0);
            y0 = y0.min(p.1);
            y1 = y1.max(p.1);
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (if axes.log_x { 0.1 } else { 0.0 }, 1.0, 0.0, 1.0);
        }
        if x1 <= x0 {
            x1 = x0 + x0.abs().max(1.0);
        }
        y0 = y0.min(0.0);
        if y1 <= y0 {
            y1 = y0 + 1.0;
        }
        y1 += 0.05 * (y1 - y0);
        let mut b = ChartBuilder::on(&root);
        b.caption(axes.title, ("sans-serif", 24)).margin(15).x_label_area_size(50).y_label_area_size(80);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart.configure_mesh().x_desc(axes.x_label).y_desc(axes.y_label).label_style(("sans-serif", 15)).draw()?;
                for (k, s) in series.iter().enumerate() {
                    let c = COLOURS[k % COLOURS.len()];
                    let pts: Vec<(f64, f64)> = s.points.iter().cloned().filter(|p| p.0.is_finite() && p.1.is_finite() && (!axes.log_x || p.0 > 0.0)).collect();
                    chart.draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))?.label(s.label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
                    if pts.len() <= 60 {
                        chart.draw_series(pts.iter().map(|p| Circle::new(*p, 3, c.filled())))?;
                    }
                }
                chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).label_font(("sans-serif", 15)).draw()?;
            }};
        }
        if axes.log_x {
            draw!(b.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?);
        } else {
            draw!(b.build_cartesian_2d(x0..x1, y0..y1)?);
        }
        root.present()?;
    }
    let tmp = path.with_extension("png.tmp");
    image::save_buffer_with_format(&tmp, &buf, w, h, image::ExtendedColorType::Rgb8, image::ImageFormat::Png)?;
    std::fs::rename(&tmp, path)?;
    Ok(())
}

/// A colour from dark blue through green to yellow for t in [0, 1] (viridis-like, by a few
/// control points): readable in grey print and for the colour-blind.
fn heat(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [(0.0, [68.0, 1.0, 84.0]), (0.25, [59.0, 82.0, 139.0]), (0.5, [33.0, 145.0, 140.0]), (0.75, [94.0, 201.0, 98.0]), (1.0, [253.0, 231.0, 37.0])];
    let t = t.clamp(0.0, 1.0);
    let k = STOPS.iter().position(|s| s.0 >= t).unwrap_or(4).max(1);
    let ((t0, c0), (t1, c1)) = (STOPS[k - 1], STOPS[k]);
    let f = (t - t0) / (t1 - t0);
    let c = |i: usize| (c0[i] + f * (c1[i] - c0[i])).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// A polar map as a top view (seed 001 fig. 10): rows are rings between their radius edges
/// (m), `values` row-major with `per_row` azimuth cells counted anticlockwise from +x (the
/// closed side, marked); unlit where a ring has no value. 760×700 PNG with a colour bar.
pub fn polar_map(path: &Path, title: &str, note: &str, unit: &str, radius_edges: &[(f64, f64)], per_row: usize, values: &[f64]) -> anyhow::Result<()> {
    register_font();
    let (w, h) = (760u32, 700u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        root.draw_text(title, &("sans-serif", 22).into_text_style(&root), (20, 15))?;
        let r_max = radius_edges.iter().map(|e| e.0.max(e.1)).fold(1e-9, f64::max);
        let vmax = values.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max).max(1e-300);
        // Negative values (a torque against the drive's sense) in blues, scaled by the most
        // negative; none, and the map is the heat scale alone.
        let vmin = values.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::min);
        let cool = |f: f64| {
            let f = f.clamp(0.0, 1.0);
            // From the unlit grey at 0 to a deep blue at the most negative value.
            RGBColor((235.0 - 205.0 * f) as u8, (235.0 - 175.0 * f) as u8, (235.0 - 55.0 * f) as u8)
        };
        let (cx, cy, rad) = (330i32, 370i32, 290.0);
        for py in (cy - rad as i32)..=(cy + rad as i32) {
            for px in (cx - rad as i32)..=(cx + rad as i32) {
                let (dx, dy) = ((px - cx) as f64, (cy - py) as f64);
                let rho = (dx * dx + dy * dy).sqrt() / rad * r_max;
                if rho > r_max {
                    continue;
                }
                let Some(row) = radius_edges.iter().position(|e| rho >= e.0.min(e.1) && rho < e.0.max(e.1)) else { continue };
                let a = dy.atan2(dx).rem_euclid(std::f64::consts::TAU);
                let cell = row * per_row + ((a / std::f64::consts::TAU * per_row as f64) as usize).min(per_row - 1);
                let v = values[cell];
                let colour = if v > 0.0 {
                    heat(v / vmax)
                } else if v < 0.0 {
                    cool(v / vmin)
                } else {
                    RGBColor(235, 235, 235)
                };
                root.draw_pixel((px, py), &colour)?;
            }
        }
        root.draw(&PathElement::new(vec![(cx + rad as i32 + 4, cy), (cx + rad as i32 + 24, cy)], BLACK.stroke_width(2)))?;
        root.draw_text("closed", &("sans-serif", 14).into_text_style(&root), (cx + rad as i32 + 2, cy + 6))?;
        root.draw_text("side", &("sans-serif", 14).into_text_style(&root), (cx + rad as i32 + 2, cy + 21))?;
        root.draw_text(note, &("sans-serif", 14).into_text_style(&root), (20, 42))?;
        root.draw_text(&format!("radius = mantle r(z), outer ring {:.1} mm; ε anticlockwise from the closed side", r_max * 1e3), &("sans-serif", 14).into_text_style(&root), (20, h as i32 - 25))?;
        // Colour bar.
        let (bx, by, bh) = (690i32, 90i32, 520i32);
        for k in 0..bh {
            let t = 1.0 - k as f64 / bh as f64;
            root.draw(&Rectangle::new([(bx, by + k), (bx + 20, by + k + 1)], heat(t).filled()))?;
        }
        root.draw_text(&format!("{vmax:.3e}"), &("sans-serif", 13).into_text_style(&root), (bx - 40, by - 18))?;
        root.draw_text("0", &("sans-serif", 13).into_text_style(&root), (bx + 5, by + bh + 5))?;
        if vmin < 0.0 {
            root.draw(&Rectangle::new([(bx, by + bh + 40), (bx + 20, by + bh + 52)], cool(1.0).filled()))?;
            root.draw_text(&format!("{vmin:.2e}"), &("sans-serif", 13).into_text_style(&root), (bx - 40, by + bh + 56))?;
        }
        root.draw_text(unit, &("sans-serif", 13).into_text_style(&root), (bx - 40, by + bh + 22))?;
        root.present()?;
    }
    let tmp = path.with_extension("png.tmp");
    image::save_buffer_with_format(&tmp, &buf, w, h, image::ExtendedColorType::Rgb8, image::ImageFormat::Png)?;
    std::fs::rename(&tmp, path)?;
    Ok(())
}
