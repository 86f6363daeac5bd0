//! A run's records into its file: the channels, one clock per channel, the scene's
//! decimation, the flushes. The same whether it works on its own thread (a single run:
//! the second core overlaps it with the model) or in the run's (a sweep that already
//! keeps every core busy: no hand-over, no second thread per case, the steps encoded
//! while still in this core's cache).

use super::writer::Writer;
use super::{io_err, timestamp, to_ns, RecordOptions, WriteStats};
use super::{EVENTS_TOPIC, SCENE_TOPIC, STEP_TOPICS, SUMMARY_METADATA};
use crate::events::Event;
use crate::foxglove as fg;
use crate::model::Outputs;
use crate::record::RecordError;
use crate::records;
use crate::scene::{self, SceneClock, SceneSpec};
use crate::summary::Summary;
use prost::Message;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

struct Channels {
    step: [u16; 6],
    events: u16,
    scene: u16,
}

fn add_channels<W: std::io::Write>(w: &mut Writer<W>) -> std::io::Result<Channels> {
    let mut schema_ids = BTreeMap::new();
    let mut schema = |w: &mut Writer<W>, name: &str| -> std::io::Result<u16> {
        if let Some(id) = schema_ids.get(name) {
            return Ok(*id);
        }
        let id = w.add_schema(name, "protobuf", crate::DESCRIPTOR_SET)?;
        schema_ids.insert(name.to_string(), id);
        Ok(id)
    };
    let mut step = [0u16; 6];
    for (i, (topic, ty)) in STEP_TOPICS.iter().enumerate() {
        let sid = schema(w, ty)?;
        step[i] = w.add_channel(sid, topic, "protobuf")?;
    }
    let sid = schema(w, "foxglove.Log")?;
    let events = w.add_channel(sid, EVENTS_TOPIC, "protobuf")?;
    let sid = schema(w, "foxglove.SceneUpdate")?;
    let scene = w.add_channel(sid, SCENE_TOPIC, "protobuf")?;
    Ok(Channels {
        step,
        events,
        scene,
    })
}

/// Writes one message's payload at the end of the chunk.
type Encode<'a> = &'a dyn Fn(&mut Vec<u8>);

/// Channel slots: the six step topics, then the events, then the scene.
const EVENT_SLOT: usize = 6;
const SCENE_SLOT: usize = 7;

/// The file and each channel's clock and count.
struct Out {
    w: Writer<BufWriter<File>>,
    seq: [u32; 8],
    last_ns: [Option<u64>; 8],
    /// What was written, and where.
    stats: WriteStats,
}

impl Out {
    fn err(&self, e: std::io::Error) -> RecordError {
        io_err(&self.stats.path, "write failed", e)
    }

    /// One message at simulated time `t` on channel slot `slot`. One clock for every
    /// record; times on a step channel strictly increase (a step shorter than 1 ns after
    /// a restart is moved on by 1 ns).
    fn put(&mut self, slot: usize, id: u16, t: f64, encode: Encode<'_>) -> Result<(), RecordError> {
        let mut ns = to_ns(t);
        if let Some(l) = self.last_ns[slot] {
            if ns <= l && slot < EVENT_SLOT {
                ns = l + 1;
            }
        }
        self.last_ns[slot] = Some(ns);
        self.seq[slot] += 1;
        self.stats.messages += 1;
        let seq = self.seq[slot];
        self.w
            .message(id, seq, ns, ns, encode)
            .map_err(|e| self.err(e))
    }
}

/// Encodes a run's steps, events and summary into an open MCAP writer.
pub(super) struct RunWriter {
    out: Out,
    ch: Channels,
    next_flush_s: f64,
    flush_interval_s: f64,
    scene_clock: SceneClock,
    spec: SceneSpec,
}

impl RunWriter {
    /// Adds the channels to `w` (whose header, metadata and attachment are written).
    pub(super) fn new(
        mut w: Writer<BufWriter<File>>,
        opts: &RecordOptions,
        spec: SceneSpec,
        path: PathBuf,
    ) -> Result<RunWriter, RecordError> {
        let ch = add_channels(&mut w).map_err(|e| io_err(&path, "cannot write the header", e))?;
        Ok(RunWriter {
            out: Out {
                w,
                seq: [0; 8],
                last_ns: [None; 8],
                stats: WriteStats {
                    path,
                    ..Default::default()
                },
            },
            ch,
            next_flush_s: opts.flush_interval_s,
            flush_interval_s: opts.flush_interval_s,
            scene_clock: SceneClock::new(opts.scene_rate_hz),
            spec,
        })
    }

    /// The writer itself (metadata and attachments before the first step).
    pub(super) fn inner(&mut self) -> &mut Writer<BufWriter<File>> {
        &mut self.out.w
    }

    /// One accepted step: its six topics, a scene frame when one is due, a flush when
    /// the interval has passed.
    pub(super) fn step(
        &mut self,
        o: &Outputs,
        d: &records::Diagnostics,
    ) -> Result<(), RecordError> {
        let t = o.state.t_s;
        // Straight into the chunk, from the plain records (no protobuf structs built
        // first, no length pass), in `STEP_TOPICS` order.
        let encoders: [Encode<'_>; 6] = [
            &|b| o.state.encode_protobuf(b),
            &|b| o.forces.encode_protobuf(b),
            &|b| o.coef.encode_protobuf(b),
            &|b| o.geom.encode_protobuf(b),
            &|b| o.derived.encode_protobuf(b),
            &|b| d.encode_protobuf(b),
        ];
        for (i, encode) in encoders.into_iter().enumerate() {
            self.out.put(i, self.ch.step[i], t, encode)?;
        }
        self.out.stats.steps += 1;
        if self.scene_clock.due(t) {
            let stamp = timestamp(t);
            let spec = &self.spec;
            self.out.put(SCENE_SLOT, self.ch.scene, t, &|b| {
                scene::encode_scene_update(spec, o, (stamp.seconds, stamp.nanos), b)
            })?;
        }
        if t >= self.next_flush_s {
            let out = &mut self.out;
            out.w.flush().map_err(|e| out.err(e))?;
            self.next_flush_s = t + self.flush_interval_s;
        }
        Ok(())
    }

    /// One event, as a `foxglove.Log`.
    pub(super) fn event(&mut self, e: &Event) -> Result<(), RecordError> {
        let level = match e.severity() {
            crate::events::Severity::Error => fg::log::Level::Error,
            crate::events::Severity::Warning => fg::log::Level::Warning,
            crate::events::Severity::Info => fg::log::Level::Info,
        };
        let log = fg::Log {
            timestamp: Some(timestamp(e.t_s)),
            level: level as i32,
            message: super::event_text(e),
            name: e.name().into(),
            file: String::new(),
            line: 0,
        };
        self.out
            .put(EVENT_SLOT, self.ch.events, e.t_s, &|b| log.encode_raw(b))
    }

    /// Completes the file: the summary's metadata record (if the run gave one), the
    /// last chunk, the summary section and the footer.
    pub(super) fn finish(self, summary: Option<&Summary>) -> Result<WriteStats, RecordError> {
        let Out {
            mut w, mut stats, ..
        } = self.out;
        let path = stats.path.clone();
        let err = |e: std::io::Error| io_err(&path, "write failed", e);
        if let Some(s) = summary {
            let json = serde_json::to_string(s).unwrap_or_default();
            w.metadata(
                SUMMARY_METADATA,
                &BTreeMap::from([("summary_json".to_string(), json)]),
            )
            .map_err(err)?;
        }
        let mut inner = w.finish().map_err(err)?;
        use std::io::Write;
        inner.flush().map_err(err)?;
        stats.bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        Ok(stats)
    }
}
