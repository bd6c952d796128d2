//! PNG plots for benchmark reports (plotters' bitmap backend drawing into memory, encoded with
//! the workspace's one PNG encoder).
//!
//! Text uses plotters' `ttf` feature, which finds a system sans-serif font through fontconfig
//! (DejaVu on the machines this was written on). Where no font can be loaded, the plots are
//! drawn again without any text (axes, bands and lines only) rather than failing the bench; the
//! returned [`Drawn`] says which happened so the report can mention it.

use std::path::Path;

use cairn_core::{Cell, Grid};
use plotters::prelude::*;

use crate::report::ReportError;

/// Whether a plot got its labels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drawn {
    /// With axis labels, caption and legend.
    WithText,
    /// Without text (no usable font).
    WithoutText,
}

/// A colour per series index, distinguishable on white.
pub fn palette(i: usize) -> RGBColor {
    const P: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    P[i % P.len()]
}

/// Median and min/max of several step curves on a common time grid.
///
/// Each curve is (t, value) samples increasing in t; between samples and after its last sample a
/// curve holds its last value (a finished run stays at its final coverage).
pub fn band(curves: &[Vec<(f64, f64)>], t_max: f64, steps: usize) -> Vec<(f64, f64, f64, f64)> {
    let steps = steps.max(1);
    let mut cursor = vec![0usize; curves.len()];
    (0..=steps)
        .map(|k| {
            let t = t_max * k as f64 / steps as f64;
            let mut vals: Vec<f64> = curves
                .iter()
                .zip(cursor.iter_mut())
                .map(|(c, at)| {
                    while *at + 1 < c.len() && c[*at + 1].0 <= t {
                        *at += 1;
                    }
                    match c.get(*at) {
                        Some(&(t0, v)) if t0 <= t => v,
                        _ => 0.0,
                    }
                })
                .collect();
            vals.sort_by(f64::total_cmp);
            let n = vals.len();
            if n == 0 {
                return (t, 0.0, 0.0, 0.0);
            }
            let median = if n % 2 == 1 {
                vals[n / 2]
            } else {
                (vals[n / 2 - 1] + vals[n / 2]) / 2.0
            };
            (t, median, vals[0], vals[n - 1])
        })
        .collect()
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> ReportError {
    ReportError::Plot {
        path: path.to_owned(),
        what: e.to_string(),
    }
}

/// One strategy's coverage curves: its name and, per seed, `(sim seconds, coverage fraction)`
/// samples.
pub type StrategyCurves = (String, Vec<Vec<(f64, f64)>>);

/// Coverage (fraction, 0–1) against sim time for every strategy (in the order given, colour i =
/// [`palette`]`(i)`): the median over seeds as a line, min–max as a shaded band.
pub fn coverage_plot(
    path: &Path,
    curves: &[StrategyCurves],
    t_max: f64,
) -> Result<Drawn, ReportError> {
    match draw_coverage(path, curves, t_max, true) {
        Ok(()) => Ok(Drawn::WithText),
        Err(_) => draw_coverage(path, curves, t_max, false)
            .map(|()| Drawn::WithoutText)
            .map_err(|e| plot_err(path, e)),
    }
}

fn draw_coverage(
    path: &Path,
    curves: &[StrategyCurves],
    t_max: f64,
    text: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let t_max = if t_max > 0.0 { t_max } else { 1.0 };
    let size = (900, 560);
    let mut buf = rgb_buffer(size)?;
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        root.fill(&WHITE)?;
        let mut builder = ChartBuilder::on(&root);
        builder.margin(15);
        if text {
            builder
                .caption("Coverage of the reachable free space", ("sans-serif", 22))
                .x_label_area_size(40)
                .y_label_area_size(55);
        }
        let mut chart = builder.build_cartesian_2d(0f64..t_max, 0f64..100f64)?;
        if text {
            chart
                .configure_mesh()
                .x_desc("sim time [s]")
                .y_desc("coverage [%]")
                .draw()?;
        } else {
            chart.configure_mesh().disable_mesh().draw()?;
        }
        for (i, (name, runs)) in curves.iter().enumerate() {
            let color = palette(i);
            let b = band(runs, t_max, 400);
            let mut poly: Vec<(f64, f64)> =
                b.iter().map(|&(t, _, lo, _)| (t, 100.0 * lo)).collect();
            poly.extend(b.iter().rev().map(|&(t, _, _, hi)| (t, 100.0 * hi)));
            chart.draw_series(std::iter::once(Polygon::new(poly, color.mix(0.18))))?;
            let line = chart.draw_series(LineSeries::new(
                b.iter().map(|&(t, m, _, _)| (t, 100.0 * m)),
                color.stroke_width(2),
            ))?;
            if text {
                line.label(name.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            }
        }
        if text {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
        }
        root.present()?;
    }
    write_png(path, &buf, size)
}

/// A map with each robot's trajectory in its own colour (robot i: [`palette`]`(i)`), start marked
/// with a circle. Free cells white, occupied black, unknown grey. `scale` pixels per cell
/// (at least 1); large maps are drawn at 1 pixel per cell.
pub fn map_plot(
    path: &Path,
    map: &Grid<Cell>,
    trajectories: &[Vec<[f64; 2]>],
    scale: u32,
) -> Result<Drawn, ReportError> {
    draw_map(path, map, trajectories, scale.max(1))
        .map(|()| Drawn::WithText)
        .map_err(|e| plot_err(path, e))
}

fn draw_map(
    path: &Path,
    map: &Grid<Cell>,
    trajectories: &[Vec<[f64; 2]>],
    scale: u32,
) -> Result<(), Box<dyn std::error::Error>> {
    let (w, h) = (map.width(), map.height());
    if w == 0 || h == 0 {
        return Err("empty map".into());
    }
    let size = (w * scale, h * scale);
    let mut buf = rgb_buffer(size)?;
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        root.fill(&RGBColor(160, 160, 160))?;
        let g = *map.geometry();
        // Image row 0 is the top; grid row 0 is the bottom.
        for y in 0..h {
            for x in 0..w {
                let c = map.get(x as i64, y as i64).copied().unwrap_or_default();
                let color = match c {
                    Cell::Free => WHITE,
                    Cell::Occupied => BLACK,
                    Cell::Unknown => continue,
                };
                let px = (x * scale) as i32;
                let py = ((h - 1 - y) * scale) as i32;
                if scale == 1 {
                    root.draw_pixel((px, py), &color)?;
                } else {
                    root.draw(&Rectangle::new(
                        [(px, py), (px + scale as i32, py + scale as i32)],
                        color.filled(),
                    ))?;
                }
            }
        }
        let to_px = |p: [f64; 2]| -> (i32, i32) {
            let [gx, gy] = g.world_to_grid(p[0], p[1]);
            (
                (gx * scale as f64).round() as i32,
                ((h as f64 - gy) * scale as f64).round() as i32,
            )
        };
        let thick = (scale / 2).clamp(1, 4);
        for (i, traj) in trajectories.iter().enumerate() {
            let color = palette(i);
            if traj.len() >= 2 {
                root.draw(&PathElement::new(
                    traj.iter().map(|&p| to_px(p)).collect::<Vec<_>>(),
                    color.stroke_width(thick),
                ))?;
            }
            if let Some(&p) = traj.first() {
                root.draw(&Circle::new(to_px(p), (3 * thick) as i32, color.filled()))?;
            }
        }
        root.present()?;
    }
    write_png(path, &buf, size)
}

/// A black RGB pixel buffer of `size` for plotters' bitmap backend.
fn rgb_buffer((w, h): (u32, u32)) -> Result<Vec<u8>, Box<dyn std::error::Error>> {
    let len = (w as usize)
        .checked_mul(h as usize)
        .and_then(|n| n.checked_mul(3))
        .ok_or("plot too large")?;
    let mut buf = Vec::new();
    buf.try_reserve_exact(len)?;
    buf.resize(len, 0);
    Ok(buf)
}

/// Writes an RGB buffer as a PNG at `path`, through a temporary file renamed into place, so a
/// reader never sees half a plot.
fn write_png(
    path: &Path,
    rgb: &[u8],
    (w, h): (u32, u32),
) -> Result<(), Box<dyn std::error::Error>> {
    let bytes = cairn_core::mapio::encode_png(rgb, w, h, 3)?;
    cairn_core::fsio::write_atomic(path, &bytes)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_core::GridGeometry;

    #[test]
    fn band_holds_last_values_and_orders() {
        let curves = vec![
            vec![(0.0, 0.0), (1.0, 0.5), (2.0, 1.0)],
            vec![(0.0, 0.0), (4.0, 0.2)],
        ];
        let b = band(&curves, 4.0, 4);
        assert_eq!(b.len(), 5);
        assert_eq!(b[1], (1.0, 0.25, 0.0, 0.5));
        assert_eq!(b[4], (4.0, 0.6, 0.2, 1.0));
    }

    #[test]
    fn plots_are_written() {
        let dir = std::env::temp_dir().join(format!("cairn-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let curves = vec![("a".to_owned(), vec![vec![(0.0, 0.0), (10.0, 0.9)]])];
        let p = dir.join("c.png");
        coverage_plot(&p, &curves, 20.0).unwrap();
        assert!(std::fs::metadata(&p).unwrap().len() > 0);
        let geo = GridGeometry::new(8, 6, 0.5, [0.0, 0.0]);
        let mut map = Grid::filled(geo, Cell::Free);
        *map.get_mut(0, 0).unwrap() = Cell::Occupied;
        let m = dir.join("m.png");
        map_plot(&m, &map, &[vec![[0.5, 0.5], [3.0, 2.0]]], 4).unwrap();
        let file = std::io::BufReader::new(std::fs::File::open(&m).unwrap());
        let info = png::Decoder::new(file).read_info().unwrap().info().size();
        assert_eq!(info, (32, 24));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
