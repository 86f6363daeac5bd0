//! The report's files: the MCAP of the aligned series on one time base, the plots.

use super::*;

/// Writes the aligned series and residual into an MCAP file on one time base.
pub fn write_mcap(r: &Report, path: &Path) -> Result<(), CompareError> {
    use prost::Message;
    let f = std::fs::File::create(path)
        .map_err(|e| unwritten(format!("{}: cannot create: {e}", path.display())))?;
    let mut w = mcap::Writer::new(std::io::BufWriter::new(f))
        .map_err(|e| unwritten(format!("{}: {e}", path.display())))?;
    let e = |x: mcap::McapError| unwritten(format!("{}: write failed: {x}", path.display()));
    let sid = w
        .add_schema("chutesim.v1.Comparison", "protobuf", crate::DESCRIPTOR_SET)
        .map_err(e)?;
    let ch = w
        .add_channel(sid, "/comparison", "protobuf", &Default::default())
        .map_err(e)?;
    let s = &r.series;
    let mut buf = vec![];
    for i in 0..s.t.len() {
        buf.clear();
        crate::pb::Comparison {
            t_s: s.t[i],
            simulated: s.simulated[i],
            measured: s.measured[i],
            residual: s.simulated[i] - s.measured[i],
        }
        .encode(&mut buf)
        .expect("encode");
        let ns = crate::recording::to_ns(s.t[i]);
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i as u32,
                log_time: ns,
                publish_time: ns,
            },
            &buf,
        )
        .map_err(e)?;
    }
    w.write_metadata(&mcap::records::Metadata {
        name: "replay.compare".into(),
        metadata: [(
            "report_json".to_string(),
            serde_json::to_string(r).unwrap_or_default(),
        )]
        .into(),
    })
    .map_err(e)?;
    w.finish().map_err(e)?;
    Ok(())
}

/// Overlay of both curves with event markers, and the residual below (SVG or PNG by
/// the file's extension).
pub fn plot(r: &Report, path: &Path) -> Result<(), CompareError> {
    plot_overlay(r, &[], path)
}

/// `plot` with further curves on the report's grid (name, values), drawn thin and grey
/// behind the simulated one (`fit` shows its start run this way).
pub fn plot_overlay(
    r: &Report,
    extra: &[(String, Vec<f64>)],
    path: &Path,
) -> Result<(), CompareError> {
    use plotters::prelude::*;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    crate::plotfont::register();
    let res = match ext.as_str() {
        "svg" => draw(
            r,
            extra,
            SVGBackend::new(path, (1200, 800)).into_drawing_area(),
        ),
        "png" => draw(
            r,
            extra,
            BitMapBackend::new(path, (1200, 800)).into_drawing_area(),
        ),
        other => {
            return Err(fail(format!(
                "--plot {}: expected a .svg or .png file, not '.{other}'",
                path.display()
            )))
        }
    };
    res.map_err(|e| unwritten(format!("--plot {}: {e}", path.display())))
}

fn draw<DB: plotters::prelude::DrawingBackend>(
    r: &Report,
    extra: &[(String, Vec<f64>)],
    root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    use plotters::prelude::*;
    {
        root.fill(&WHITE)?;
        let (top, bottom) = root.split_vertically((68).percent());
        let s = &r.series;
        let (t0, t1) = (s.t[0], *s.t.last().unwrap());
        // The phases' own peaks (the run's at its steps, the log's sample) beside the
        // curves on the grid, which can fall below them.
        let marks: Vec<f64> = r
            .peaks
            .iter()
            .flat_map(|p| [p.run_peak, p.measured])
            .collect();
        let lo = s
            .simulated
            .iter()
            .chain(&s.measured)
            .chain(extra.iter().flat_map(|e| e.1.iter()))
            .chain(&marks)
            .cloned()
            .filter(|v| v.is_finite())
            .fold(f64::INFINITY, f64::min);
        let hi = s
            .simulated
            .iter()
            .chain(&s.measured)
            .chain(extra.iter().flat_map(|e| e.1.iter()))
            .chain(&marks)
            .cloned()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        let pad = 0.05 * (hi - lo).max(1e-9);
        let mut ch = ChartBuilder::on(&top)
            .caption(
                format!(
                    "{}: simulated (blue) and measured (red), aligned by {:+.4} s",
                    r.signal, r.alignment.offset_s
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))?;
        ch.configure_mesh()
            .x_desc("recording time (s)")
            .y_desc(r.unit.as_str())
            .draw()?;
        ch.draw_series(LineSeries::new(
            s.t.iter().cloned().zip(s.measured.iter().cloned()),
            RED.stroke_width(1),
        ))?
        .label("measured")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        for (name, v) in extra {
            let grey = RGBColor(110, 110, 110);
            ch.draw_series(LineSeries::new(
                s.t.iter()
                    .cloned()
                    .zip(v.iter().cloned())
                    .filter(|(_, y)| y.is_finite()),
                grey.stroke_width(1),
            ))?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey));
        }
        ch.draw_series(LineSeries::new(
            s.t.iter().cloned().zip(s.simulated.iter().cloned()),
            BLUE.stroke_width(2),
        ))?
        .label("simulated")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        let inside = |t: f64, v: f64| t >= t0 && t <= t1 && v.is_finite();
        ch.draw_series(
            r.peaks
                .iter()
                .filter(|p| inside(p.measured_t_s, p.measured))
                .map(|p| Circle::new((p.measured_t_s, p.measured), 4, RED.filled())),
        )?
        .label("measured peak (the log's sample)")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, RED.filled()));
        ch.draw_series(
            r.peaks
                .iter()
                .filter(|p| inside(p.run_peak_t_s, p.run_peak))
                .map(|p| Cross::new((p.run_peak_t_s, p.run_peak), 5, BLUE.stroke_width(2))),
        )?
        .label("run peak (at its steps)")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, BLUE.stroke_width(2)));
        let shown: Vec<&(String, f64)> = s
            .events
            .iter()
            .filter(|(name, te)| {
                *te >= t0
                    && *te <= t1
                    && !matches!(
                        name.as_str(),
                        // The integrator's own switches are not events of the flight.
                        "first_motion"
                            | "end"
                            | "stage_peak"
                            | "snatch_peak"
                            | "riser_stretch"
                            | "integrator_switch"
                    )
            })
            .collect();
        // Labels in rows, so that close events do not write over each other: a label's
        // width is taken as 7 px a character on the plot's ~1100 px, a row as 15 px of
        // its ~480.
        let (w_px, h_px) = ch.plotting_area().dim_in_pixel();
        let per_px_t = (t1 - t0) / f64::from(w_px.max(1));
        let row_h = (hi - lo + 2.0 * pad) * 15.0 / f64::from(h_px.max(1));
        let rows = label_rows(
            &shown
                .iter()
                .map(|(name, te)| (*te, *te + 7.0 * name.len() as f64 * per_px_t))
                .collect::<Vec<_>>(),
        );
        for ((name, te), row) in shown.iter().zip(rows) {
            ch.draw_series(std::iter::once(PathElement::new(
                vec![(*te, lo - pad), (*te, hi + pad)],
                BLACK.mix(0.3),
            )))?;
            ch.draw_series(std::iter::once(Text::new(
                name.clone(),
                (*te, hi + pad - row_h * (row as f64 + 0.2)),
                ("sans-serif", 12).into_font(),
            )))?;
        }
        ch.configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()?;
        let res: Vec<f64> = s
            .simulated
            .iter()
            .zip(&s.measured)
            .map(|(a, b)| a - b)
            .collect();
        let rl = res.iter().cloned().fold(f64::INFINITY, f64::min);
        let rh = res.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let rp = 0.05 * (rh - rl).max(1e-9);
        let mut ch2 = ChartBuilder::on(&bottom)
            .caption("residual: simulated - measured", ("sans-serif", 14))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, (rl - rp)..(rh + rp))?;
        ch2.configure_mesh()
            .x_desc("recording time (s)")
            .y_desc(r.unit.as_str())
            .draw()?;
        ch2.draw_series(LineSeries::new(s.t.iter().cloned().zip(res), BLACK))?;
        root.present()?;
        Ok(())
    }
}

/// The row (0 the top) of each label spanning `[x0, x1]`, in order of `x0`: the first
/// row whose last label ends before this one starts.
pub(crate) fn label_rows(spans: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..spans.len()).collect();
    order.sort_by(|&a, &b| spans[a].0.total_cmp(&spans[b].0));
    let mut ends: Vec<f64> = vec![];
    let mut row = vec![0; spans.len()];
    for i in order {
        let (x0, x1) = spans[i];
        let r = ends.iter().position(|&e| e < x0).unwrap_or(ends.len());
        if r == ends.len() {
            ends.push(x1);
        } else {
            ends[r] = x1;
        }
        row[i] = r;
    }
    row
}

#[cfg(test)]
mod tests {
    use super::label_rows;

    #[test]
    fn overlapping_labels_go_to_separate_rows_and_apart_ones_share_the_top() {
        // Two apart, then three on top of each other, then one after them all.
        let rows = label_rows(&[(0.0, 1.0), (2.0, 3.0), (2.5, 3.5), (2.6, 3.6), (10.0, 11.0)]);
        assert_eq!(rows, vec![0, 0, 1, 2, 0]);
        // No two labels in one row overlap, for any order given.
        let spans = [(5.0, 6.0), (0.0, 2.0), (1.0, 3.0), (2.5, 4.0), (1.5, 2.2)];
        let rows = label_rows(&spans);
        for i in 0..spans.len() {
            for j in 0..i {
                if rows[i] == rows[j] {
                    assert!(spans[i].1 < spans[j].0 || spans[j].1 < spans[i].0);
                }
            }
        }
    }
}
