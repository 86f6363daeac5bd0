//! Sinks for what a run computes: the run loop hands each accepted step and each event
//! to a `Recorder`; recorders never feed back into the run.

use crate::events::Event;
use crate::model::Outputs;
use crate::records;
use crate::summary::Summary;

/// A recorder could not take data (disk full, unwritable path, broken stream...).
#[derive(Debug, thiserror::Error)]
#[error("{what}: {message}")]
pub struct RecordError {
    pub what: String,
    pub message: String,
}

/// One accepted step as the run loop hands it on.
#[derive(Debug, Clone, Copy)]
pub struct StepView<'a> {
    pub out: &'a Outputs,
    pub diag: &'a records::Diagnostics,
}

/// A sink for a run's steps and events. `finish` is called exactly once, also after a
/// failed run, with the summary as far as it got.
pub trait Recorder {
    /// Takes one accepted step.
    fn step(&mut self, s: StepView<'_>) -> Result<(), RecordError>;
    /// Takes one event (in the order they were found).
    fn event(&mut self, e: &Event) -> Result<(), RecordError>;
    /// Completes the record.
    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError>;
}

/// Records nothing (benchmarks, `--no-record`).
#[derive(Debug, Default)]
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn step(&mut self, _: StepView<'_>) -> Result<(), RecordError> {
        Ok(())
    }
    fn event(&mut self, _: &Event) -> Result<(), RecordError> {
        Ok(())
    }
    fn finish(&mut self, _: &Summary) -> Result<(), RecordError> {
        Ok(())
    }
}

/// Keeps everything in memory (tests, post-processing in-process).
#[derive(Debug, Default, Clone)]
pub struct MemoryRecorder {
    pub steps: Vec<Outputs>,
    pub diagnostics: Vec<records::Diagnostics>,
    pub events: Vec<Event>,
    pub finished: bool,
}

impl Recorder for MemoryRecorder {
    fn step(&mut self, s: StepView<'_>) -> Result<(), RecordError> {
        self.steps.push(s.out.clone());
        self.diagnostics.push(*s.diag);
        Ok(())
    }
    fn event(&mut self, e: &Event) -> Result<(), RecordError> {
        self.events.push(e.clone());
        Ok(())
    }
    fn finish(&mut self, _: &Summary) -> Result<(), RecordError> {
        self.finished = true;
        Ok(())
    }
}

/// Hands everything to several recorders in turn.
pub struct Fanout<'a> {
    pub sinks: Vec<&'a mut dyn Recorder>,
}

impl Recorder for Fanout<'_> {
    fn step(&mut self, s: StepView<'_>) -> Result<(), RecordError> {
        for r in self.sinks.iter_mut() {
            r.step(s)?;
        }
        Ok(())
    }
    fn event(&mut self, e: &Event) -> Result<(), RecordError> {
        for r in self.sinks.iter_mut() {
            r.event(e)?;
        }
        Ok(())
    }
    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError> {
        // Finish every sink even when one fails; report the first failure.
        let mut first = None;
        for r in self.sinks.iter_mut() {
            if let Err(e) = r.finish(summary) {
                first.get_or_insert(e);
            }
        }
        first.map_or(Ok(()), Err)
    }
}
