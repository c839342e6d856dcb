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
                    chart
                        .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))?
                        .label(s.label)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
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
