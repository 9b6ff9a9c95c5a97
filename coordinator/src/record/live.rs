//! The results written as the run goes, into the work directory `DIR.partial`:
//! `timeseries.csv` (a line per step), `periods.csv` (the measures of each whole stroke
//! period, the rows of `summary.json`'s `per_period`) and `recording.mcap` (chunked).
//!
//! What reaches the disk when: every line goes into a buffer; at each period end the
//! buffers are written out and the recording's chunk is closed (so a SIGKILL loses at most
//! the current period of these files); the text files are also written out whenever
//! [`TEXT_FLUSH_EVERY`] of wall time has passed (periods of the seed's grid take a quarter of
//! an hour; the recording's chunks keep to period ends, which makes its bytes independent of
//! timing); and [`LiveFiles::sync`] (before each checkpoint) writes out and fsyncs the text
//! files. A resumed run rewrites all three from the checkpoint's samples through the
//! very same calls ([`LiveFiles::create`]), so the files continue without a gap or a
//! duplicate line and equal an uninterrupted run's byte for byte. The text files are written
//! with the `csv` crate, whose buffer plays the part of a `BufWriter`.

use super::mcap::McapStream;
use super::summary::{measure_period, period_steps, PeriodMeasures};
use super::Recorder;
use shared::Spec;
use std::fs::File;
use std::path::{Path, PathBuf};

/// The time series file's name.
pub const TIMESERIES: &str = "timeseries.csv";
/// The per-period file's name.
pub const PERIODS: &str = "periods.csv";
/// The recording's name.
pub const RECORDING: &str = "recording.mcap";

/// Longest wall time the text files' lines stay in memory.
pub const TEXT_FLUSH_EVERY: std::time::Duration = std::time::Duration::from_secs(10);

/// A write that failed, with the file it was for.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct LiveError {
    /// The file.
    pub path: PathBuf,
    /// What went wrong (the operating system's words, e.g. "No space left on device").
    pub message: String,
}

/// The three files being written.
pub struct LiveFiles {
    dir: PathBuf,
    timeseries: csv::Writer<File>,
    periods: csv::Writer<File>,
    mcap: McapStream,
    period_steps: usize,
    /// Samples already written (rows of the recorder).
    written: usize,
    /// Frames already written.
    frames: usize,
    /// When the text files were last written out.
    text_flushed: std::time::Instant,
}

fn write_period<W: std::io::Write>(w: &mut csv::Writer<W>, m: &PeriodMeasures) -> csv::Result<()> {
    w.write_field(m.period.to_string())?;
    for x in m.values() {
        w.write_field(format!("{x:?}"))?;
    }
    w.write_record(None::<&[u8]>)
}

impl LiveFiles {
    /// Creates (or truncates) the three files in `dir` and writes everything `rec` holds so
    /// far, as the live run would have.
    pub fn create(dir: &Path, rec: &Recorder, spec: &Spec) -> Result<LiveFiles, LiveError> {
        let err = |name: &str| {
            let path = dir.join(name);
            move |e: &dyn std::fmt::Display| LiveError {
                path,
                message: e.to_string(),
            }
        };
        let open = |name: &str| {
            File::create(dir.join(name))
                .map(csv::Writer::from_writer)
                .map_err(|e| err(name)(&e))
        };
        let mut timeseries = open(TIMESERIES)?;
        super::timeseries::write_header(&mut timeseries).map_err(|e| err(TIMESERIES)(&e))?;
        let mut periods = open(PERIODS)?;
        periods
            .write_record(std::iter::once("period").chain(PeriodMeasures::NAMES))
            .map_err(|e| err(PERIODS)(&e))?;
        let mcap = McapStream::create(&dir.join(RECORDING)).map_err(|e| err(RECORDING)(&e))?;
        let mut files = LiveFiles {
            dir: dir.to_path_buf(),
            timeseries,
            periods,
            mcap,
            period_steps: period_steps(spec),
            written: 0,
            frames: 0,
            text_flushed: std::time::Instant::now(),
        };
        // The initial frame has no sample.
        files.write_frames_up_to(rec, 0)?;
        while files.written < rec.rows.len() {
            files.write_next(rec, spec)?;
        }
        // The text files are flushed; the recording's open chunk is not: its chunks must end
        // where an uninterrupted run's end (at period ends), whatever step this resumes at.
        files.flush_text()?;
        Ok(files)
    }

    fn error(&self, name: &str, e: &dyn std::fmt::Display) -> LiveError {
        LiveError {
            path: self.dir.join(name),
            message: e.to_string(),
        }
    }

    fn write_frames_up_to(&mut self, rec: &Recorder, step: u64) -> Result<(), LiveError> {
        while let Some(frame) = rec.frames.get(self.frames).filter(|f| f.step <= step) {
            let row = rec
                .rows
                .get(self.written.wrapping_sub(1))
                .filter(|_| self.written > 0);
            self.mcap
                .frame(rec, frame, row)
                .map_err(|e| self.error(RECORDING, &e))?;
            self.frames += 1;
        }
        Ok(())
    }

    /// Writes the next sample of `rec` not yet written, its frame if it has one, and at a
    /// period end the period's measures, then flushes.
    fn write_next(&mut self, rec: &Recorder, spec: &Spec) -> Result<(), LiveError> {
        let row = &rec.rows[self.written];
        super::timeseries::write_row(&mut self.timeseries, row)
            .map_err(|e| self.error(TIMESERIES, &e))?;
        self.written += 1;
        self.write_frames_up_to(rec, row.step)?;
        if self.written.is_multiple_of(self.period_steps) {
            let m = measure_period(rec, spec, self.written / self.period_steps - 1);
            write_period(&mut self.periods, &m).map_err(|e| self.error(PERIODS, &e))?;
            self.flush()?;
        }
        Ok(())
    }

    /// Writes what `rec` gained since the last call (one step, in the run).
    pub fn append(&mut self, rec: &Recorder, spec: &Spec) -> Result<(), LiveError> {
        while self.written < rec.rows.len() {
            self.write_next(rec, spec)?;
        }
        if self.text_flushed.elapsed() >= TEXT_FLUSH_EVERY {
            self.flush_text()?;
        }
        Ok(())
    }

    /// Hands every buffered line and the current chunk to the operating system (at period
    /// ends only, see [`LiveFiles::create`]).
    fn flush(&mut self) -> Result<(), LiveError> {
        self.flush_text()?;
        self.mcap.flush().map_err(|e| self.error(RECORDING, &e))
    }

    fn flush_text(&mut self) -> Result<(), LiveError> {
        self.text_flushed = std::time::Instant::now();
        self.timeseries
            .flush()
            .map_err(|e| self.error(TIMESERIES, &e))?;
        self.periods.flush().map_err(|e| self.error(PERIODS, &e))
    }

    /// Writes out and fsyncs the text files (the recording's chunks reach the disk at period
    /// ends and are synced at [`LiveFiles::finish`]; a crash may cost its last chunks, never
    /// its readability).
    pub fn sync(&mut self) -> Result<(), LiveError> {
        self.flush_text()?;
        self.timeseries
            .get_ref()
            .sync_data()
            .map_err(|e| self.error(TIMESERIES, &e))?;
        self.periods
            .get_ref()
            .sync_data()
            .map_err(|e| self.error(PERIODS, &e))
    }

    /// Completes the recording (summary section, footer) and syncs all three files.
    pub fn finish(mut self) -> Result<(), LiveError> {
        self.sync()?;
        let recording = self.dir.join(RECORDING);
        self.mcap.finish().map_err(|e| LiveError {
            path: recording,
            message: e.to_string(),
        })
    }
}
