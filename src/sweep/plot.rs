//! The sweep's plot: a result column against the first varied input.

use super::SweepError;
use std::path::Path;

/// Plots `y` against `x` (the first varied input, or a result column), one curve per
/// series: a value of the second varied input (labelled `series_label = value`), or a
/// label of its own where `series_label` is empty (several plotted columns).
pub fn plot(
    points: &[(f64, String, f64)],
    x_label: &str,
    series_label: &str,
    y_label: &str,
    path: &Path,
) -> Result<(), SweepError> {
    plot_styled(points, x_label, series_label, y_label, path, true)
}

/// `plot`, the points of a series joined by a line (`connect`) or apart (a scatter).
/// No finite point (every case failed, or none has the figure) leaves no axis range to
/// draw (plotters would search for ticks over an infinite one for ever): refused.
fn something_to_plot(
    points: &[(f64, String, f64)],
    x_label: &str,
    y_label: &str,
    path: &Path,
) -> Result<(), SweepError> {
    if points.iter().any(|p| p.0.is_finite() && p.2.is_finite()) {
        return Ok(());
    }
    Err(SweepError::Output(format!(
        "{}: nothing to plot: no case has a finite {y_label} against {x_label} (every case failed, or none reached it)",
        path.display()
    )))
}

pub fn plot_styled(
    points: &[(f64, String, f64)],
    x_label: &str,
    series_label: &str,
    y_label: &str,
    path: &Path,
    connect: bool,
) -> Result<(), SweepError> {
    use plotters::prelude::*;
    something_to_plot(points, x_label, y_label, path)?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    fn draw<DB: DrawingBackend>(
        root: DrawingArea<DB, plotters::coord::Shift>,
        points: &[(f64, String, f64)],
        xl: &str,
        sl: &str,
        yl: &str,
        connect: bool,
    ) -> Result<(), Box<dyn std::error::Error>>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let pts: Vec<_> = points
            .iter()
            .filter(|p| p.0.is_finite() && p.2.is_finite())
            .collect();
        let (x0, x1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.0), a.1.max(p.0))
        });
        let (y0, y1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.2), a.1.max(p.2))
        });
        let pad = 0.05 * (y1 - y0).max(1e-9);
        let mut ch = ChartBuilder::on(&root)
            .caption(
                if sl.is_empty() {
                    format!("{yl} against {xl}")
                } else {
                    format!("{yl} against {xl}, one curve per {sl}")
                },
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1.max(x0 + 1e-9), (y0 - pad)..(y1 + pad))?;
        // Ticks at four significant digits ("550000", not "550000.0"; "0.0123").
        let tick = |v: &f64| crate::units::rounded(*v, 4);
        ch.configure_mesh()
            .x_desc(xl)
            .y_desc(yl)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .draw()?;
        let mut series: Vec<String> = vec![];
        for p in &pts {
            if !series.contains(&p.1) {
                series.push(p.1.clone());
            }
        }
        for (k, s) in series.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            let mut line: Vec<(f64, f64)> = pts
                .iter()
                .filter(|p| &p.1 == s)
                .map(|p| (p.0, p.2))
                .collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            let drawn = if connect { line.clone() } else { vec![] };
            ch.draw_series(LineSeries::new(drawn, color.stroke_width(2)))?
                .label(if s.is_empty() {
                    yl.to_string()
                } else if sl.is_empty() {
                    s.clone()
                } else {
                    format!("{sl} = {s}")
                })
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            ch.draw_series(
                line.into_iter()
                    .map(|(x, y)| Circle::new((x, y), 3, color.filled())),
            )?;
        }
        ch.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()?;
        root.present()?;
        Ok(())
    }
    crate::plotfont::register();
    let r = match ext.as_str() {
        "svg" => draw(
            SVGBackend::new(path, (1000, 700)).into_drawing_area(),
            points,
            x_label,
            series_label,
            y_label,
            connect,
        ),
        "png" => draw(
            BitMapBackend::new(path, (1000, 700)).into_drawing_area(),
            points,
            x_label,
            series_label,
            y_label,
            connect,
        ),
        _ => {
            return Err(SweepError::Input(format!(
                "--plot {}: expected a .svg or .png file",
                path.display()
            )))
        }
    };
    r.map_err(|e| SweepError::Output(format!("--plot {}: {e}", path.display())))
}
