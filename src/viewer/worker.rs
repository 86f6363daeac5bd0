//! The worker that logs batches of steps, the 3D view, events and documents to one
//! recording stream, and the default blueprint.

use super::*;
use crate::events::Severity;

/// The run's description as a Markdown document.
pub(super) fn run_document(info: &RunInfo) -> String {
    let m = info.metadata();
    let mut s = String::from("# chutesim run\n\n");
    for k in [
        "version",
        "git_commit",
        "command_line",
        "input_file",
        "input_sha256",
        "wall_clock_start_utc",
    ] {
        if let Some(v) = m.get(k) {
            s.push_str(&format!("- **{k}**: `{v}`\n"));
        }
    }
    if !info.overrides.is_empty() {
        s.push_str("\n## Overrides\n\n");
        for o in &info.overrides {
            s.push_str(&format!("- `{o}`\n"));
        }
    }
    s.push_str("\n## Resolved input\n\n```toml\n");
    s.push_str(&info.resolved_toml);
    s.push_str("\n```\n");
    s
}

/// Builds the chunks of one destination and hands them to its stream.
pub(super) struct Worker {
    rec: RecordingStream,
    spec: SceneSpec,
    clock: SceneClock,
    paths: [Vec<EntityPath>; 6],
    bag_shown: bool,
    ring_shown: bool,
    /// Live: the sink to watch, and where to say the viewer is gone.
    pub(super) grpc: Option<(Arc<rerun::sink::GrpcSink>, GoneSlot)>,
}

pub(super) fn paths_of<M: Fields>(prefix: &str) -> Vec<EntityPath> {
    M::NAMES
        .iter()
        .map(|n| EntityPath::from(format!("{prefix}/{n}")))
        .collect()
}

type Rr<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

impl Worker {
    pub(super) fn new(rec: RecordingStream, spec: SceneSpec, scene_rate_hz: f64) -> Worker {
        // Entity prefixes are the MCAP topics, in their order.
        let e = crate::recording::STEP_TOPICS.map(|(topic, _)| topic);
        Worker {
            rec,
            spec,
            clock: SceneClock::new(scene_rate_hz),
            paths: [
                paths_of::<records::State>(e[0]),
                paths_of::<records::Forces>(e[1]),
                paths_of::<records::Coefficients>(e[2]),
                paths_of::<records::Geometry>(e[3]),
                paths_of::<records::Derived>(e[4]),
                paths_of::<records::Diagnostics>(e[5]),
            ],
            bag_shown: false,
            ring_shown: false,
            grpc: None,
        }
    }

    /// Whether the viewer is gone for good (said once through the shared slot).
    fn viewer_gone(&self) -> bool {
        let Some((sink, slot)) = &self.grpc else {
            return false;
        };
        let mut slot = slot.lock().unwrap_or_else(|p| p.into_inner());
        if slot.is_none() {
            *slot = gone(sink);
        }
        slot.is_some()
    }

    /// Logs what comes until the end of the run, then flushes: a file without a time
    /// limit, a live viewer until the deadline the end of the run set.
    pub(super) fn run(
        mut self,
        rx: Receiver<Msg>,
        queued: &AtomicUsize,
        run_doc: &str,
        live: bool,
    ) -> Done {
        let mut flush_by = None;
        let r = (|| -> Rr<()> {
            self.begin(run_doc)?;
            for m in rx.iter() {
                match m {
                    // A viewer that is gone takes nothing more: what comes is let go.
                    Msg::Steps(b) => {
                        if !self.viewer_gone() {
                            self.steps(&b)?;
                        }
                        queued.fetch_sub(b.len(), Ordering::Relaxed);
                    }
                    Msg::Event(e) if !self.viewer_gone() => self.event(&e)?,
                    Msg::Event(_) => {}
                    Msg::Finish(s, by) => {
                        flush_by = by;
                        self.rec.log_static(
                            "summary",
                            &rerun::TextDocument::from_markdown(format!(
                                "```\n{}\n```",
                                crate::report::text(&s, crate::units::System::Si)
                            )),
                        )?;
                        break;
                    }
                }
            }
            Ok(())
        })();
        let flushed = match (live, flush_by) {
            (false, _) => self.rec.flush_blocking(),
            (true, by) => self.rec.flush_with_timeout(
                by.map_or(Duration::ZERO, |b| {
                    b.saturating_duration_since(Instant::now())
                })
                .max(Duration::from_millis(1)),
            ),
        };
        r.map_err(|e| e.to_string())?;
        flushed.map_err(|e| format!("flush: {e}"))?;
        // Closing the stream closes the file (its sink's writer is joined on drop).
        drop(self.rec);
        Ok(())
    }

    fn begin(&mut self, run_doc: &str) -> Rr<()> {
        let rec = &self.rec;
        rec.set_log_tick_enabled(false);
        rec.set_log_time_enabled(false);
        rec.send_blueprint_opts(&bp::BlueprintOpts {
            blueprint: blueprint(),
            activation: bp::BlueprintActivation {
                make_active: true,
                make_default: true,
            },
        })?;
        rec.log_static("run", &rerun::TextDocument::from_markdown(run_doc))?;
        // x (the flight path) points down: the view shows the descent as a person sees
        // it, forebody below, lines and canopy trailing above, side-on by default.
        rec.log_static("scene", &rerun::ViewCoordinates::DFR())?;
        // The frame moves with the forebody: it stays at the origin. A store-like
        // ellipsoid along x, scaled to the canopy for visibility (as in the MCAP view).
        let r0 = self.spec.nominal_radius_m as f32;
        rec.log_static(
            "scene/forebody",
            &rerun::Ellipsoids3D::from_centers_and_half_sizes(
                [[0.15 * r0, 0.0, 0.0]],
                [[0.15 * r0, 0.04 * r0, 0.04 * r0]],
            )
            .with_colors([rerun::Color::from_rgb(64, 115, 217)])
            .with_fill_mode(rerun::FillMode::Solid),
        )?;
        // The frame moves with the forebody (origin on it); a faint box around the whole
        // stretched-out system (lines and canopy, strained by a fifth, two nominal radii
        // across) makes the view frame forebody, lines and canopy together at every
        // time instead of a close-up of the first frame.
        let len = 1.2 * self.spec.length_m as f32;
        rec.log_static(
            "scene/extent",
            &rerun::Boxes3D::from_centers_and_half_sizes(
                [[-0.5 * len + 0.15 * r0, 0.0, 0.0]],
                [[0.5 * len + 0.15 * r0, r0, r0]],
            )
            .with_colors([rerun::Color::from_unmultiplied_rgba(128, 128, 128, 40)]),
        )?;
        Ok(())
    }

    fn steps(&mut self, b: &[(Outputs, records::Diagnostics)]) -> Rr<()> {
        let time = TimeColumn::new_duration_secs(TIMELINE, b.iter().map(|(o, _)| o.state.t_s));
        self.topic(0, &time, b.iter().map(|(o, _)| &o.state), b.len())?;
        self.topic(1, &time, b.iter().map(|(o, _)| &o.forces), b.len())?;
        self.topic(2, &time, b.iter().map(|(o, _)| &o.coef), b.len())?;
        self.topic(3, &time, b.iter().map(|(o, _)| &o.geom), b.len())?;
        self.topic(4, &time, b.iter().map(|(o, _)| &o.derived), b.len())?;
        self.topic(5, &time, b.iter().map(|(_, d)| d), b.len())?;
        for (o, _) in b {
            if self.clock.due(o.state.t_s) {
                self.scene(o)?;
            }
        }
        Ok(())
    }

    fn topic<'a, M: Fields + 'a>(
        &self,
        i: usize,
        time: &TimeColumn,
        msgs: impl Iterator<Item = &'a M>,
        n: usize,
    ) -> Rr<()> {
        let mut cols = vec![Vec::with_capacity(n); M::NAMES.len()];
        for m in msgs {
            m.push_columns(&mut cols);
        }
        for (path, col) in self.paths[i].iter().zip(cols) {
            self.rec.send_columns(
                path.clone(),
                [time.clone()],
                rerun::Scalars::new(col).columns_of_unit_batches()?,
            )?;
        }
        Ok(())
    }

    fn scene(&mut self, o: &Outputs) -> Rr<()> {
        let rec = &self.rec;
        rec.set_duration_secs(TIMELINE, o.state.t_s);
        let f = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32];
        let segs = scene::line_segments(&self.spec, o);
        rec.log(
            "scene/lines",
            &rerun::LineStrips3D::new(segs.iter().map(|s| [f(s[0]), f(s[1])]))
                .with_colors([rerun::Color::from_rgb(180, 180, 180)]),
        )?;
        let r0 = self.spec.nominal_radius_m as f32;
        if o.state.phase == 1 {
            let x = (o.state.bag_position_m - o.state.forebody_position_m) as f32;
            let d = 0.03 * r0;
            rec.log(
                "scene/bag",
                &rerun::Ellipsoids3D::from_centers_and_half_sizes([[x, 0.0, 0.0]], [[d, d, d]])
                    .with_colors([rerun::Color::from_rgb(230, 153, 26)])
                    .with_fill_mode(rerun::FillMode::Solid),
            )?;
            self.bag_shown = true;
        } else if self.bag_shown {
            rec.log("scene/bag", &rerun::Ellipsoids3D::clear_fields())?;
            self.bag_shown = false;
        }
        if let Some(m) = scene::canopy_mesh(&self.spec, o) {
            rec.log(
                "scene/canopy",
                &rerun::Mesh3D::new(m.vertices.iter().map(|v| f(*v)))
                    .with_triangle_indices(
                        m.triangles
                            .iter()
                            .map(|t| rerun::TriangleIndices((*t).into())),
                    )
                    .with_albedo_factor(rerun::Rgba32::from_unmultiplied_rgba(242, 115, 26, 217)),
            )?;
        }
        match scene::reefing_ring(&self.spec, o) {
            Some(mut pts) => {
                pts.push(pts[0]);
                rec.log(
                    "scene/reefing_ring",
                    &rerun::LineStrips3D::new([pts.into_iter().map(f).collect::<Vec<_>>()])
                        .with_colors([rerun::Color::from_rgb(217, 26, 26)])
                        .with_radii([rerun::Radius::new_ui_points(2.0)]),
                )?;
                self.ring_shown = true;
            }
            None if self.ring_shown => {
                rec.log("scene/reefing_ring", &rerun::LineStrips3D::clear_fields())?;
                self.ring_shown = false;
            }
            None => {}
        }
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Rr<()> {
        self.rec.set_duration_secs(TIMELINE, e.t_s);
        let level = match e.severity() {
            Severity::Error => rerun::TextLogLevel::ERROR,
            Severity::Warning => rerun::TextLogLevel::WARN,
            Severity::Info => rerun::TextLogLevel::INFO,
        };
        self.rec.log(
            "events",
            &rerun::TextLog::new(event_text(e)).with_level(level),
        )?;
        Ok(())
    }
}

/// The layout a viewer opens on: accelerometer, loads and radii on the left, the 3D
/// view above the event log on the right.
pub fn blueprint() -> bp::Blueprint {
    let plots = bp::Vertical::new([
        bp::TimeSeriesView::new("Forebody deceleration (g, axial accelerometer, aft +)")
            .with_contents(["/derived/deceleration_g"])
            .into(),
        bp::TimeSeriesView::new("Loads (N; member traces: all members of a kind together, the summary's table per member)")
            .with_contents([
                "/derived/parachute_load_n",
                "/forces/line_tension_n",
                "/forces/radial_tension_n",
                "/forces/reef_radial_n",
            ])
            .into(),
        bp::TimeSeriesView::new("Radii R/R0 (skirt, canopy = D_p/D_0)")
            .with_contents([
                "/geometry/skirt_radius_ratio",
                "/geometry/canopy_radius_ratio",
            ])
            .into(),
        bp::Horizontal::new(
            [
                ("Dynamic pressure (Pa)", "/derived/dynamic_pressure_pa"),
                ("Mach", "/derived/mach"),
                ("Velocity (m/s)", "/state/forebody_velocity_m_s"),
                ("Altitude (m)", "/state/altitude_m"),
            ]
            .map(|(title, entity)| {
                bp::TimeSeriesView::new(title)
                    .with_contents([entity])
                    .into()
            }),
        )
        .into(),
    ]);
    let right = bp::Vertical::new([
        bp::Spatial3DView::new("System")
            .with_origin("/scene")
            .into(),
        bp::TextLogView::new("Events")
            .with_contents(["/events"])
            .into(),
    ]);
    bp::Blueprint::new(bp::Horizontal::new([plots.into(), right.into()]))
        // Following: a live view's time cursor moves with the data as it arrives.
        .with_time_panel(
            bp::TimePanel::new()
                .with_timeline(TIMELINE)
                .with_play_state(bp::components::PlayState::Following),
        )
}
