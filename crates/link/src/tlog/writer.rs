//! The tlog writer: one record per frame, `time_us` (UNIX µs, big-endian u64) then the frame's
//! bytes exactly as they went over the wire (see the [module doc](super)). The caller gives
//! the time (the edge loop reads the wall clock with [`unix_time_us`]); the writer never reads
//! a clock itself. Write errors are returned and counted; nothing is retried.

use super::TlogError;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// What a writer wrote.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct TlogWriteStats {
    /// Where (empty for a writer that is not a file).
    pub path: String,
    pub records: u64,
    /// Bytes written (timestamps included).
    pub bytes: u64,
    /// Records that could not be written (the first error is logged as a warning).
    pub write_errors: u64,
}

/// Appends tlog records to `W`.
pub struct TlogWriter<W: Write = BufWriter<File>> {
    w: W,
    stats: TlogWriteStats,
}

impl TlogWriter<BufWriter<File>> {
    /// Create (or truncate) the file at `path`.
    pub fn create(path: &Path) -> Result<Self, TlogError> {
        let f = File::create(path).map_err(|source| TlogError::Create {
            path: path.display().to_string(),
            source,
        })?;
        let mut w = Self::new(BufWriter::with_capacity(64 * 1024, f));
        w.stats.path = path.display().to_string();
        Ok(w)
    }
}

impl<W: Write> TlogWriter<W> {
    pub fn new(w: W) -> Self {
        Self {
            w,
            stats: TlogWriteStats::default(),
        }
    }

    /// Append one record: `time_us` (UNIX µs) and one whole frame.
    pub fn write_record(&mut self, time_us: u64, frame: &[u8]) -> std::io::Result<()> {
        let r = self
            .w
            .write_all(&time_us.to_be_bytes())
            .and_then(|_| self.w.write_all(frame));
        match &r {
            Ok(()) => {
                self.stats.records += 1;
                self.stats.bytes += (8 + frame.len()) as u64;
            }
            Err(e) => {
                if self.stats.write_errors == 0 {
                    tracing::warn!("tlog {}: write failed: {e}", self.stats.path);
                }
                self.stats.write_errors += 1;
            }
        }
        r
    }

    /// Flush what is buffered (a failure is counted as one write error).
    pub fn flush(&mut self) -> std::io::Result<()> {
        let r = self.w.flush();
        if let Err(e) = &r {
            tracing::warn!("tlog {}: flush failed: {e}", self.stats.path);
            self.stats.write_errors += 1;
        }
        r
    }

    pub fn stats(&self) -> &TlogWriteStats {
        &self.stats
    }

    /// The underlying writer (flushed first by the caller if it matters).
    pub fn into_inner(self) -> W {
        self.w
    }
}

/// The wall clock as UNIX time (µs); 0 before 1970. Read at the edge only.
pub fn unix_time_us() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_micros().min(u64::MAX as u128) as u64)
        .unwrap_or(0)
}
