//! The tlog reader: records cut at their boundaries, frames checked and decoded by the link's
//! [`FrameParser`] (one record's frame pushed as one datagram), resynchronisation past bad
//! bytes, every byte accounted for in [`TlogStats`] (see the [module doc](super)).

use super::{TlogError, TlogMessage, TlogStats, RESYNC_WINDOW_US};
use crate::frame::{known_id, FrameParser, Framing};
use std::ops::Range;
use std::path::Path;

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
const TIME_LEN: usize = 8;
const SIGNATURE_LEN: usize = 13;

/// What is at a candidate record boundary.
enum Candidate {
    /// A good frame of our dialect: the record's length (time + frame) and the message.
    Frame(usize, TlogMessage),
    /// A frame of an id our dialect does not define: the record's length and the id.
    Unknown(usize, u32),
    /// Not a record, or one the file's end cuts.
    Bad,
    Incomplete,
}

/// Iterator over the decoded records of a tlog held in memory.
pub struct TlogReader {
    data: Vec<u8>,
    pos: usize,
    parser: FrameParser,
    last: Range<usize>,
    stats: TlogStats,
}

impl TlogReader {
    /// A reader over the bytes of a log.
    pub fn from_bytes(data: Vec<u8>) -> Self {
        let stats = TlogStats {
            bytes_total: data.len() as u64,
            ..TlogStats::default()
        };
        Self {
            data,
            pos: 0,
            parser: FrameParser::with_framing(Framing::Datagram),
            last: 0..0,
            stats,
        }
    }

    /// Read the whole file at `path`.
    pub fn open(path: &Path) -> Result<Self, TlogError> {
        let data = std::fs::read(path).map_err(|source| TlogError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Ok(Self::from_bytes(data))
    }

    /// What was read so far (complete once the iterator returned `None`).
    pub fn stats(&self) -> &TlogStats {
        &self.stats
    }

    /// The raw frame bytes (signature included, timestamp excluded) of the message the last
    /// `next` returned.
    pub fn last_raw(&self) -> &[u8] {
        &self.data[self.last.clone()]
    }

    fn time_at(&self, p: usize) -> u64 {
        let mut t = [0u8; TIME_LEN];
        t.copy_from_slice(&self.data[p..p + TIME_LEN]);
        u64::from_be_bytes(t)
    }

    /// Whether a record of `len` bytes at `p` ends where the file ends or where another
    /// record (a timestamp, then a start byte) may begin.
    fn aligned_after(&self, p: usize, len: usize) -> bool {
        let next = p + len;
        next + TIME_LEN >= self.data.len() || matches!(self.data[next + TIME_LEN], STX_V1 | STX_V2)
    }

    /// The record at `p`, if one starts there.
    fn candidate(&mut self, p: usize) -> Candidate {
        let d = &self.data;
        if p + TIME_LEN >= d.len() {
            return Candidate::Incomplete;
        }
        let s = p + TIME_LEN;
        let v2 = match d[s] {
            STX_V2 => true,
            STX_V1 => false,
            _ => return Candidate::Bad,
        };
        let hdr_len = if v2 { 10 } else { 6 };
        if s + hdr_len > d.len() {
            return Candidate::Incomplete;
        }
        let flags = if v2 { d[s + 2] } else { 0 };
        if flags & !1 != 0 {
            return Candidate::Bad;
        }
        let sig = if flags & 1 != 0 { SIGNATURE_LEN } else { 0 };
        let total = hdr_len + d[s + 1] as usize + 2 + sig;
        if s + total > d.len() {
            return Candidate::Incomplete;
        }
        let id = if v2 {
            u32::from_le_bytes([d[s + 7], d[s + 8], d[s + 9], 0])
        } else {
            d[s + 5] as u32
        };
        let len = TIME_LEN + total;
        if !known_id(id) {
            return if self.aligned_after(p, len) {
                Candidate::Unknown(len, id)
            } else {
                Candidate::Bad
            };
        }
        self.parser.push(&d[s..s + total]);
        match self.parser.next_frame() {
            Some((header, msg, version)) if self.parser.last_frame().len() == total => {
                let time_us = self.time_at(p);
                Candidate::Frame(
                    len,
                    TlogMessage {
                        time_us,
                        header,
                        msg,
                        version,
                    },
                )
            }
            _ => Candidate::Bad,
        }
    }

    /// Whether `t` may follow the last good record's time while resynchronising.
    fn plausible(&self, t: u64) -> bool {
        match self.stats.last_time_us {
            Some(last) => t.abs_diff(last) <= RESYNC_WINDOW_US,
            None => true,
        }
    }

    /// After a bad or cut record at `pos`: the next offset where a valid record starts
    /// (counted as skipped), or the end (the rest counted as a truncated tail when the first
    /// candidate was cut, else as skipped).
    fn resync(&mut self, cut: bool) -> Option<Candidate> {
        let from = self.pos;
        let mut q = from + 1;
        while q + TIME_LEN < self.data.len() {
            if matches!(self.data[q + TIME_LEN], STX_V1 | STX_V2) && self.plausible(self.time_at(q))
            {
                let c = self.candidate(q);
                if matches!(c, Candidate::Frame(..) | Candidate::Unknown(..)) {
                    if cut {
                        // A record cut short before another one: it was a bad record.
                        self.stats.bad_records += 1;
                    }
                    self.stats.skipped_bytes += (q - from) as u64;
                    self.stats.resyncs += 1;
                    self.pos = q;
                    return Some(c);
                }
            }
            q += 1;
        }
        let rest = (self.data.len() - from) as u64;
        if cut {
            self.stats.truncated_tail_bytes += rest;
        } else {
            self.stats.skipped_bytes += rest;
        }
        self.pos = self.data.len();
        None
    }

    fn count_time(&mut self, t: u64) {
        if let Some(last) = self.stats.last_time_us {
            if t < last {
                self.stats.time_backwards += 1;
            }
        }
        self.stats.first_time_us.get_or_insert(t);
        self.stats.last_time_us = Some(t);
    }
}

impl Iterator for TlogReader {
    type Item = TlogMessage;

    fn next(&mut self) -> Option<TlogMessage> {
        while self.pos < self.data.len() {
            let c = match self.candidate(self.pos) {
                Candidate::Bad => {
                    self.stats.bad_records += 1;
                    self.resync(false)?
                }
                Candidate::Incomplete => self.resync(true)?,
                c => c,
            };
            match c {
                Candidate::Frame(len, m) => {
                    let start = self.pos + TIME_LEN;
                    self.last = start..self.pos + len;
                    self.pos += len;
                    self.stats.bytes_in_records += len as u64;
                    self.stats.messages += 1;
                    if m.version == mavlink_core::MavlinkVersion::V1 {
                        self.stats.v1_frames += 1;
                    }
                    *self
                        .stats
                        .by_id
                        .entry(mavlink_core::Message::message_id(&m.msg))
                        .or_default() += 1;
                    self.count_time(m.time_us);
                    return Some(m);
                }
                Candidate::Unknown(len, id) => {
                    let t = self.time_at(self.pos);
                    self.count_time(t);
                    self.pos += len;
                    self.stats.bytes_in_records += len as u64;
                    *self.stats.by_id.entry(id).or_default() += 1;
                    *self.stats.unknown_ids.entry(id).or_default() += 1;
                }
                // `resync` returns only records; should it not, end rather than loop.
                Candidate::Bad | Candidate::Incomplete => self.pos = self.data.len(),
            }
        }
        None
    }
}
