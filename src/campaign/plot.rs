//! The campaign's figures: each parameter's estimates with the chosen dispersion
//! (`dispersions.svg`), and each stage's exceedance curve (`exceedance.svg`).

use super::montecarlo::Loads;
use super::{io, CampaignError, ParamDispersion};
use crate::dist::Family;
use plotters::prelude::*;
use std::path::Path;

type Res = Result<(), Box<dyn std::error::Error>>;

/// One panel per parameter: a constant's histogram of estimates (with their intervals
/// as bars below it) and the chosen density; a trend's estimates against the condition
/// with their intervals, the location line and its 5-95 % band.
pub fn dispersions(disp: &[ParamDispersion], path: &Path) -> Result<(), CampaignError> {
    let h = 420 * disp.len().max(1) as u32;
    crate::plotfont::register();
    let root = SVGBackend::new(path, (1000, h)).into_drawing_area();
    let draw = || -> Res {
        root.fill(&WHITE)?;
        let panels = root.split_evenly((disp.len().max(1), 1));
        for (d, area) in disp.iter().zip(panels) {
            let m = &d.fitted.model;
            let title = format!(
                "{}: {} ({} tests, {})",
                d.path,
                d.fitted.family.name(),
                d.fitted.n,
                d.condition
                    .as_deref()
                    .map_or("constant".to_string(), |c| format!("trend in {c}"))
            );
            match &d.condition {
                None => {
                    let xs: Vec<f64> = d.points.iter().map(|p| p.1).collect();
                    let dist = m.at(0.0);
                    let (mut x0, mut x1) = (dist.quantile(0.002), dist.quantile(0.998));
                    for p in &d.points {
                        x0 = x0.min(p.2[0]);
                        x1 = x1.max(p.2[1]);
                    }
                    if !(x1 > x0) {
                        x1 = x0 + 1e-9;
                    }
                    let bins = 10usize;
                    let w = (x1 - x0) / bins as f64;
                    let mut counts = vec![0usize; bins];
                    for x in &xs {
                        let b =
                            (((x - x0) / w).floor() as isize).clamp(0, bins as isize - 1) as usize;
                        counts[b] += 1;
                    }
                    let n = xs.len() as f64;
                    let dens_max = (0..=400)
                        .map(|i| dist.pdf(x0 + (x1 - x0) * i as f64 / 400.0))
                        .filter(|v| v.is_finite())
                        .fold(0.0, f64::max);
                    let hist_max = counts
                        .iter()
                        .map(|&c| c as f64 / (n * w))
                        .fold(0.0, f64::max);
                    let ymax = dens_max.max(hist_max) * 1.25;
                    let mut ch = ChartBuilder::on(&area)
                        .caption(title, ("sans-serif", 18))
                        .margin(12)
                        .x_label_area_size(40)
                        .y_label_area_size(70)
                        .build_cartesian_2d(x0..x1, (-0.15 * ymax)..ymax)?;
                    ch.configure_mesh()
                        .x_desc(format!("{} ({})", d.path, d.unit))
                        .y_desc("density")
                        .draw()?;
                    ch.draw_series(counts.iter().enumerate().map(|(b, &c)| {
                        let a = x0 + b as f64 * w;
                        Rectangle::new(
                            [(a, 0.0), (a + w, c as f64 / (n * w))],
                            BLUE.mix(0.3).filled(),
                        )
                    }))?
                    .label("estimates (histogram)")
                    .legend(|(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 20, y + 5)], BLUE.mix(0.3).filled())
                    });
                    let curve: Vec<(f64, f64)> = (0..=400)
                        .map(|i| {
                            let x = x0 + (x1 - x0) * i as f64 / 400.0;
                            (x, dist.pdf(x))
                        })
                        .collect();
                    ch.draw_series(LineSeries::new(curve, RED.stroke_width(2)))?
                        .label(format!(
                            "{} (the parameter's own scatter)",
                            d.fitted.family.name()
                        ))
                        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
                    // Each estimate's interval, stacked below the axis.
                    for (i, p) in d.points.iter().enumerate() {
                        let y =
                            -0.02 * ymax - 0.12 * ymax * i as f64 / d.points.len().max(1) as f64;
                        ch.draw_series(std::iter::once(PathElement::new(
                            vec![(p.2[0], y), (p.2[1], y)],
                            BLACK,
                        )))?;
                        ch.draw_series(std::iter::once(Circle::new((p.1, y), 2, BLACK.filled())))?;
                    }
                    ch.configure_series_labels()
                        .border_style(BLACK)
                        .background_style(WHITE.mix(0.8))
                        .draw()?;
                }
                Some(cond) => {
                    let (mut c0, mut c1) = (f64::INFINITY, f64::NEG_INFINITY);
                    let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
                    for p in &d.points {
                        c0 = c0.min(p.0);
                        c1 = c1.max(p.0);
                        y0 = y0.min(p.2[0]);
                        y1 = y1.max(p.2[1]);
                    }
                    let pad = 0.05 * (c1 - c0).max(1e-9);
                    let (c0, c1) = (c0 - pad, c1 + pad);
                    let band: Vec<(f64, f64, f64, f64)> = (0..=200)
                        .map(|i| {
                            let c = c0 + (c1 - c0) * i as f64 / 200.0;
                            let dd = m.at(c);
                            (c, dd.loc, dd.quantile(0.05), dd.quantile(0.95))
                        })
                        .collect();
                    for b in &band {
                        y0 = y0.min(b.2);
                        y1 = y1.max(b.3);
                    }
                    let ypad = 0.05 * (y1 - y0).max(1e-12);
                    let mut ch = ChartBuilder::on(&area)
                        .caption(title, ("sans-serif", 18))
                        .margin(12)
                        .x_label_area_size(40)
                        .y_label_area_size(80)
                        .build_cartesian_2d(c0..c1, (y0 - ypad)..(y1 + ypad))?;
                    ch.configure_mesh()
                        .x_desc(if d.condition_unit.is_empty() {
                            cond.to_string()
                        } else {
                            format!("{cond} ({})", d.condition_unit)
                        })
                        .y_desc(format!("{} ({})", d.path, d.unit))
                        .draw()?;
                    let mut poly: Vec<(f64, f64)> = band.iter().map(|b| (b.0, b.3)).collect();
                    poly.extend(band.iter().rev().map(|b| (b.0, b.2)));
                    ch.draw_series(std::iter::once(Polygon::new(poly, RED.mix(0.15).filled())))?
                        .label("5 % .. 95 % of the dispersion")
                        .legend(|(x, y)| {
                            Rectangle::new([(x, y - 5), (x + 20, y + 5)], RED.mix(0.15).filled())
                        });
                    let what = match d.fitted.family {
                        Family::Normal | Family::Uniform => "mean",
                        Family::Lognormal => "median",
                        Family::Triangular => "mode",
                    };
                    ch.draw_series(LineSeries::new(
                        band.iter().map(|b| (b.0, b.1)),
                        RED.stroke_width(2),
                    ))?
                    .label(format!("trend ({what})"))
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
                    for p in &d.points {
                        ch.draw_series(std::iter::once(PathElement::new(
                            vec![(p.0, p.2[0]), (p.0, p.2[1])],
                            BLACK,
                        )))?;
                    }
                    let observed = |i: usize| {
                        d.sample
                            .lim
                            .get(i)
                            .is_none_or(|l| *l == super::dispersion::Limit::Observed)
                    };
                    ch.draw_series(
                        d.points
                            .iter()
                            .enumerate()
                            .filter(|(i, _)| observed(*i))
                            .map(|(_, p)| Circle::new((p.0, p.1), 3, BLACK.filled())),
                    )?
                    .label("estimates, 95 % intervals")
                    .legend(|(x, y)| Circle::new((x + 10, y), 3, BLACK.filled()));
                    if (0..d.points.len()).any(|i| !observed(i)) {
                        ch.draw_series(
                            d.points
                                .iter()
                                .enumerate()
                                .filter(|(i, _)| !observed(*i))
                                .map(|(_, p)| Circle::new((p.0, p.1), 4, BLACK.stroke_width(1))),
                        )?
                        .label("censored: only a limit resolved (open)")
                        .legend(|(x, y)| Circle::new((x + 10, y), 4, BLACK.stroke_width(1)));
                    }
                    ch.configure_series_labels()
                        .border_style(BLACK)
                        .background_style(WHITE.mix(0.8))
                        .draw()?;
                }
            }
        }
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| io(path, e))
}

/// Each stage's exceedance curve (the fraction of cases whose peak exceeds a load) on
/// a logarithmic probability axis, the 99.865th percentile and its tolerance bound
/// marked.
pub fn exceedance(l: &Loads, path: &Path) -> Result<(), CampaignError> {
    crate::plotfont::register();
    let root = SVGBackend::new(path, (1000, 700)).into_drawing_area();
    let draw = || -> Res {
        root.fill(&WHITE)?;
        let n = l.ok_cases.max(1) as f64;
        let pmin = (0.5 / n).min(1e-3);
        let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
        for (_, v) in &l.samples {
            x0 = x0.min(v[0]);
            x1 = x1.max(*v.last().unwrap_or(&0.0));
        }
        for r in &l.stages {
            if let Some(b) = r.stats.upper_bound_n {
                x1 = x1.max(b);
            }
        }
        let x0 = (x0 * 0.9).max(0.0);
        let x1 = (x1 * 1.05).max(x0 + 1.0);
        let mut ch = ChartBuilder::on(&root)
            .caption(
                format!(
                    "Exceedance of each stage's peak load ({} cases; dot: {}th percentile, triangle: its {:.0} % upper bound)",
                    l.ok_cases,
                    super::loads::DESIGN_PERCENTILE,
                    100.0 * super::loads::CONFIDENCE
                ),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, (pmin..1.0).log_scale())?;
        ch.configure_mesh()
            .x_desc("peak load (N)")
            .y_desc("probability of exceeding")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()?;
        let p_design = 1.0 - super::loads::DESIGN_PERCENTILE / 100.0;
        ch.draw_series(std::iter::once(PathElement::new(
            vec![(x0, p_design), (x1, p_design)],
            BLACK.mix(0.4),
        )))?
        .label(format!(
            "{:.3} % exceedance ({}th percentile)",
            100.0 * p_design,
            super::loads::DESIGN_PERCENTILE
        ))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.4)));
        for (k, (name, v)) in l.samples.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            let m = v.len() as f64;
            let pts: Vec<(f64, f64)> = v
                .iter()
                .enumerate()
                .map(|(i, &x)| (x, ((m - i as f64) / (m + 1.0)).max(pmin)))
                .collect();
            ch.draw_series(LineSeries::new(pts, color.stroke_width(2)))?
                .label(name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            if let Some(r) = l.stages.iter().find(|r| &r.name == name) {
                if let Some(p) = r.stats.percentiles.get("99.865") {
                    ch.draw_series(std::iter::once(Circle::new(
                        (*p, p_design),
                        5,
                        color.filled(),
                    )))?;
                }
                if let Some(b) = r.stats.upper_bound_n {
                    ch.draw_series(std::iter::once(TriangleMarker::new(
                        (b, p_design),
                        7,
                        color.filled(),
                    )))?;
                    ch.draw_series(std::iter::once(PathElement::new(
                        vec![(b, pmin), (b, p_design)],
                        color.mix(0.5),
                    )))?;
                }
            }
        }
        ch.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| io(path, e))
}
