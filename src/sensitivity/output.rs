//! A study's outputs: the JSON (`{"method", "samples", "evaluations", "failed", "seed",
//! "figures": {NAME: {"mean", "variance", "inputs": {PATH: {...}}}}}`), a long CSV (one
//! row per figure, input and index), the text table, and a bar chart per figure with the
//! intervals, inputs ranked.

use super::{FigureIndices, Index, Method};
use std::fmt::Write as _;
use std::path::Path;

/// Everything a study found.
#[derive(Debug, Clone)]
pub struct Study {
    pub method: Method,
    pub samples: usize,
    pub evaluations: usize,
    pub failed: usize,
    pub seed: u64,
    pub paths: Vec<String>,
    /// Per figure: its indices, or why they were refused.
    pub figures: Vec<(String, Result<FigureIndices, String>)>,
}

impl Study {
    /// The JSON document (a refused figure holds its reason as `"refused"`).
    pub fn json(&self) -> serde_json::Value {
        let mut figures = serde_json::Map::new();
        for (name, f) in &self.figures {
            let v = match f {
                Ok(f) => {
                    let mut inputs = serde_json::Map::new();
                    for (p, i) in self.paths.iter().zip(&f.inputs) {
                        inputs.insert(p.clone(), serde_json::to_value(i).unwrap_or_default());
                    }
                    let mut m = serde_json::json!({
                        "mean": f.mean,
                        "variance": f.variance,
                        "inputs": inputs,
                    });
                    if let (Some(r), Some(o)) = (&f.rule, m.as_object_mut()) {
                        o.insert("rule".into(), serde_json::json!(r));
                    }
                    m
                }
                Err(why) => serde_json::json!({ "refused": why }),
            };
            figures.insert(name.clone(), v);
        }
        serde_json::json!({
            "method": self.method,
            "samples": self.samples,
            "evaluations": self.evaluations,
            "failed": self.failed,
            "seed": self.seed,
            "figures": figures,
        })
    }

    /// The long CSV: `figure,input,index,value,ci95_lo,ci95_hi`.
    pub fn csv(&self) -> String {
        let mut o = String::from("figure,input,index,value,ci95_lo,ci95_hi\n");
        for (name, f) in &self.figures {
            let Ok(f) = f else { continue };
            for (p, i) in self.paths.iter().zip(&f.inputs) {
                let rows: Vec<(&str, f64, Option<[f64; 2]>)> = match *i {
                    Index::Sobol {
                        s1,
                        s1_ci95,
                        st,
                        st_ci95,
                    } => vec![("S1", s1, Some(s1_ci95)), ("ST", st, Some(st_ci95))],
                    Index::Morris {
                        mu_star,
                        mu_star_ci95,
                        sigma,
                    } => vec![
                        ("mu_star", mu_star, Some(mu_star_ci95)),
                        ("sigma", sigma, None),
                    ],
                    Index::Shapley { sh, sh_ci95 } => vec![("Sh", sh, Some(sh_ci95))],
                };
                for (k, v, ci) in rows {
                    let (lo, hi) = ci.map_or((String::new(), String::new()), |c| {
                        (c[0].to_string(), c[1].to_string())
                    });
                    let _ = writeln!(o, "{name},{p},{k},{v},{lo},{hi}");
                }
            }
        }
        o
    }

    /// The text table, inputs ranked per figure.
    pub fn text(&self) -> String {
        let mut o = String::new();
        let _ = writeln!(
            o,
            "{} indices: {} samples, {} runs ({} failed), seed {}",
            self.method, self.samples, self.evaluations, self.failed, self.seed
        );
        let w = self.paths.iter().map(|p| p.len()).max().unwrap_or(5).max(5);
        for (name, f) in &self.figures {
            let _ = writeln!(o, "\n{name}");
            let f = match f {
                Ok(f) => f,
                Err(why) => {
                    let _ = writeln!(o, "  {why}");
                    continue;
                }
            };
            let _ = writeln!(o, "  mean {:.6e}, variance {:.6e}", f.mean, f.variance);
            if let Some(r) = &f.rule {
                let _ = writeln!(o, "  {r}");
            }
            let head = match self.method {
                Method::Sobol => format!(
                    "  {:<w$} {:>8} {:>19} {:>8} {:>19}",
                    "input", "S1", "95 %", "ST", "95 %"
                ),
                Method::Morris => format!(
                    "  {:<w$} {:>12} {:>27} {:>12}",
                    "input", "mu*", "95 %", "sigma"
                ),
                Method::Shapley => format!("  {:<w$} {:>8} {:>19}", "input", "Sh", "95 %"),
            };
            let _ = writeln!(o, "{head}");
            for i in ranked(f) {
                let p = &self.paths[i];
                let line = match f.inputs[i] {
                    Index::Sobol {
                        s1,
                        s1_ci95: a,
                        st,
                        st_ci95: b,
                    } => format!(
                        "  {p:<w$} {s1:>8.4} [{:>7.4}, {:>7.4}] {st:>8.4} [{:>7.4}, {:>7.4}]",
                        a[0], a[1], b[0], b[1]
                    ),
                    Index::Morris {
                        mu_star,
                        mu_star_ci95: a,
                        sigma,
                    } => format!(
                        "  {p:<w$} {mu_star:>12.5e} [{:>11.5e}, {:>11.5e}] {sigma:>12.5e}",
                        a[0], a[1]
                    ),
                    Index::Shapley { sh, sh_ci95: a } => {
                        format!("  {p:<w$} {sh:>8.4} [{:>7.4}, {:>7.4}]", a[0], a[1])
                    }
                };
                let _ = writeln!(o, "{line}");
            }
        }
        o
    }

    /// A bar chart per figure (stacked), each input's ranking index with its interval,
    /// inputs ranked (.svg or .png).
    pub fn plot(&self, path: &Path) -> Result<(), String> {
        use plotters::prelude::*;
        let shown: Vec<(&String, &FigureIndices)> = self
            .figures
            .iter()
            .filter_map(|(n, f)| f.as_ref().ok().map(|f| (n, f)))
            .collect();
        if shown.is_empty() {
            return Err(format!(
                "--plot {}: no figure has indices to plot",
                path.display()
            ));
        }
        let label = match self.method {
            Method::Sobol => "total index S_T (first order S_1: dark)",
            Method::Morris => "mu* (mean absolute elementary effect, per unit of probability)",
            Method::Shapley => "Shapley effect",
        };
        fn draw<DB: DrawingBackend>(
            root: DrawingArea<DB, plotters::coord::Shift>,
            s: &Study,
            shown: &[(&String, &FigureIndices)],
            label: &str,
        ) -> Result<(), Box<dyn std::error::Error>>
        where
            DB::ErrorType: 'static,
        {
            root.fill(&WHITE)?;
            let panels = root.split_evenly((shown.len(), 1));
            for (area, (name, f)) in panels.iter().zip(shown) {
                let order = ranked(f);
                let k = order.len();
                let hi = f
                    .inputs
                    .iter()
                    .map(|i| {
                        let (v, c) = i.rank();
                        v.max(c[1])
                    })
                    .filter(|x| x.is_finite())
                    .fold(0.0f64, f64::max)
                    .max(1e-12)
                    * 1.1;
                let lo = f
                    .inputs
                    .iter()
                    .map(|i| i.rank().1[0].min(0.0))
                    .filter(|x| x.is_finite())
                    .fold(0.0f64, f64::min);
                let mut ch = ChartBuilder::on(area)
                    .caption(
                        format!("{name}: {} ({label})", s.method),
                        ("sans-serif", 16),
                    )
                    .margin(10)
                    .x_label_area_size(40)
                    .y_label_area_size(60)
                    .build_cartesian_2d((0..k).into_segmented(), lo..hi)?;
                let names: Vec<String> = order.iter().map(|&i| s.paths[i].clone()).collect();
                ch.configure_mesh()
                    .disable_x_mesh()
                    .x_label_formatter(&|x| match x {
                        SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                        _ => String::new(),
                    })
                    .draw()?;
                for (slot, &i) in order.iter().enumerate() {
                    let (v, c) = f.inputs[i].rank();
                    let x0 = SegmentValue::Exact(slot);
                    let x1 = SegmentValue::Exact(slot + 1);
                    ch.draw_series(std::iter::once(Rectangle::new(
                        [(x0, 0.0), (x1, v.max(lo))],
                        BLUE.mix(0.35).filled(),
                    )))?;
                    if let Index::Sobol { s1, .. } = f.inputs[i] {
                        ch.draw_series(std::iter::once(Rectangle::new(
                            [
                                (SegmentValue::Exact(slot), 0.0),
                                (SegmentValue::Exact(slot + 1), s1.max(lo).min(v)),
                            ],
                            BLUE.mix(0.8).filled(),
                        )))?;
                    }
                    if c[0].is_finite() && c[1].is_finite() {
                        let x = SegmentValue::CenterOf(slot);
                        ch.draw_series(std::iter::once(PathElement::new(
                            vec![(x.clone(), c[0]), (x, c[1])],
                            BLACK.stroke_width(2),
                        )))?;
                    }
                }
            }
            root.present()?;
            Ok(())
        }
        crate::plotfont::register();
        let h = 320 * shown.len() as u32 + 60;
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let r = match ext.as_str() {
            "svg" => draw(
                SVGBackend::new(path, (1000, h)).into_drawing_area(),
                self,
                &shown,
                label,
            ),
            "png" => draw(
                BitMapBackend::new(path, (1000, h)).into_drawing_area(),
                self,
                &shown,
                label,
            ),
            _ => {
                return Err(format!(
                    "--plot {}: expected a .svg or .png file",
                    path.display()
                ))
            }
        };
        r.map_err(|e| format!("--plot {}: {e}", path.display()))
    }
}

/// The inputs of `f`, largest ranking index first.
fn ranked(f: &FigureIndices) -> Vec<usize> {
    let mut o: Vec<usize> = (0..f.inputs.len()).collect();
    o.sort_by(|&a, &b| f.inputs[b].rank().0.total_cmp(&f.inputs[a].rank().0));
    o
}
