//! MAVLink framing over a byte stream: v1 (0xFE) and v2 (0xFD) frames, CRC with the
//! message's CRC_EXTRA, signature bytes skipped, with a counter for every kind of bad input.
//!
//! Input: bytes as they arrive (any split, several frames per datagram, garbage between).
//! Output: decoded `(MavHeader, MavMessage)` of our dialect. Frames that fail are counted in
//! [`FrameStats`] and logged at debug level; they never reach the caller. After a CRC error or
//! an unreadable header the parser resynchronises on the next start byte after the failed
//! one; a well-formed frame of an unknown or undecodable message is skipped whole.

use super::dialect::MavMessage;
use mavlink_core::{MavHeader, MavlinkVersion, Message};

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
const MAX_FRAME: usize = 280;

/// Counters of what the parser saw.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct FrameStats {
    pub frames_ok: u64,
    pub crc_errors: u64,
    pub unknown_ids: u64,
    /// Known id but payload not decodable (e.g. invalid enum value).
    pub malformed: u64,
    /// Bytes skipped while searching for a start byte.
    pub bytes_skipped: u64,
}

/// Incremental frame parser with a fixed-size buffer.
#[derive(Debug)]
pub struct FrameParser {
    buf: Vec<u8>,
    pub stats: FrameStats,
}

impl Default for FrameParser {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameParser {
    pub fn new() -> Self {
        Self {
            buf: Vec::with_capacity(4096),
            stats: FrameStats::default(),
        }
    }

    /// Append received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// The next good frame, if a complete one is buffered.
    pub fn next_frame(&mut self) -> Option<(MavHeader, MavMessage, MavlinkVersion)> {
        loop {
            if !self.sync() {
                return None;
            }
            let layout = match self.layout() {
                Extent::Incomplete => return None,
                Extent::Resync => {
                    self.buf.drain(..1);
                    continue;
                }
                Extent::Frame(l) => l,
            };
            if let Some(frame) = self.take(layout) {
                return Some(frame);
            }
        }
    }

    /// Drop the bytes before the first start byte (counted); false when none is buffered.
    fn sync(&mut self) -> bool {
        match self.buf.iter().position(|&b| b == STX_V1 || b == STX_V2) {
            None => {
                self.stats.bytes_skipped += self.buf.len() as u64;
                self.buf.clear();
                false
            }
            Some(s) => {
                if s > 0 {
                    self.stats.bytes_skipped += s as u64;
                    self.buf.drain(..s);
                }
                true
            }
        }
    }

    /// The extent of the frame starting at `buf[0]` (a start byte).
    fn layout(&mut self) -> Extent {
        let v2 = self.buf[0] == STX_V2;
        let hdr_len = if v2 { 10 } else { 6 };
        if self.buf.len() < hdr_len {
            return Extent::Incomplete;
        }
        let len = self.buf[1] as usize;
        let signed = v2 && (self.buf[2] & 0x01) != 0;
        if v2 && (self.buf[2] & !0x01) != 0 {
            // Unknown incompatibility flag: the frame cannot be read; resync.
            tracing::debug!(
                flags = self.buf[2],
                "MAVLink v2 frame with unknown incompat flags"
            );
            self.stats.malformed += 1;
            return Extent::Resync;
        }
        let total = hdr_len + len + 2 + if signed { 13 } else { 0 };
        if self.buf.len() < total {
            if self.buf.len() > MAX_FRAME * 8 {
                // Never happens for valid input (total ≤ 280); bound memory anyway.
                return Extent::Resync;
            }
            return Extent::Incomplete;
        }
        Extent::Frame(Layout {
            v2,
            hdr_len,
            len,
            total,
        })
    }

    /// Check and decode the complete frame `l` at the buffer's start and consume it (or only
    /// its start byte after a CRC error); `None` when it is not a good frame.
    fn take(&mut self, l: Layout) -> Option<(MavHeader, MavMessage, MavlinkVersion)> {
        let b = &self.buf;
        let (seq, sys, comp, id) = if l.v2 {
            (b[4], b[5], b[6], u32::from_le_bytes([b[7], b[8], b[9], 0]))
        } else {
            (b[2], b[3], b[4], b[5] as u32)
        };
        let end = l.hdr_len + l.len;
        let payload = &b[l.hdr_len..end];
        let crc_rx = u16::from_le_bytes([b[end], b[end + 1]]);
        let version = if l.v2 {
            MavlinkVersion::V2
        } else {
            MavlinkVersion::V1
        };
        let extra = <MavMessage as Message>::extra_crc(id);
        let crc = mavlink_core::calculate_crc(&b[1..end], extra);
        let parsed = MavMessage::parse(version, id, payload);
        let unknown = matches!(
            parsed,
            Err(mavlink_core::error::ParserError::UnknownMessage { .. })
        );
        if crc != crc_rx {
            if unknown {
                tracing::debug!(id, "MAVLink frame with unknown message id");
                self.stats.unknown_ids += 1;
                // A well-formed frame of an unknown message: skip it whole.
                self.buf.drain(..l.total);
            } else {
                tracing::debug!(id, "MAVLink frame with CRC error");
                self.stats.crc_errors += 1;
                self.buf.drain(..1);
            }
            return None;
        }
        self.buf.drain(..l.total);
        match parsed {
            Ok(msg) => {
                self.stats.frames_ok += 1;
                let header = MavHeader {
                    system_id: sys as u32,
                    component_id: comp,
                    sequence: seq,
                };
                Some((header, msg, version))
            }
            Err(e) => {
                tracing::debug!(id, error = %e, "undecodable MAVLink payload");
                if unknown {
                    self.stats.unknown_ids += 1;
                } else {
                    self.stats.malformed += 1;
                }
                None
            }
        }
    }
}

/// Where a frame starting at the buffer's start ends.
enum Extent {
    /// More bytes are needed.
    Incomplete,
    /// Not a readable frame: drop its start byte and search again.
    Resync,
    Frame(Layout),
}

/// A complete frame's layout: version, header and payload lengths, total bytes (with CRC
/// and signature).
#[derive(Clone, Copy)]
struct Layout {
    v2: bool,
    hdr_len: usize,
    len: usize,
    total: usize,
}

/// Serialise one message as a MAVLink 2 frame.
pub fn encode(header: MavHeader, msg: &MavMessage, out: &mut Vec<u8>) {
    // Writing into a Vec cannot fail.
    let _ = mavlink_core::write_v2_msg(out, header, msg);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dialect::*;

    fn hb() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_FIXED_WING,
            autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    fn frame(msg: &MavMessage) -> Vec<u8> {
        let mut v = Vec::new();
        encode(
            MavHeader {
                system_id: 1,
                component_id: 1,
                sequence: 7,
            },
            msg,
            &mut v,
        );
        v
    }

    /// Every good frame buffered in `p`.
    fn count_frames(p: &mut FrameParser) -> usize {
        let mut got = 0;
        while p.next_frame().is_some() {
            got += 1;
        }
        got
    }

    #[test]
    fn byte_by_byte_and_garbage() {
        let mut p = FrameParser::new();
        let mut bytes = vec![0x00, 0x11, 0xFD, 0x03];
        bytes.extend(frame(&hb()));
        bytes.extend([0x55; 5]);
        bytes.extend(frame(&hb()));
        let mut got = 0;
        for b in bytes {
            p.push(&[b]);
            while p.next_frame().is_some() {
                got += 1;
            }
        }
        assert_eq!(got, 2);
        assert_eq!(p.stats.frames_ok, 2);
    }

    #[test]
    fn crc_error_counted_and_next_frame_kept() {
        let mut p = FrameParser::new();
        let mut bad = frame(&hb());
        let n = bad.len();
        bad[n - 1] ^= 0xFF;
        p.push(&bad);
        p.push(&frame(&hb()));
        let got = count_frames(&mut p);
        assert_eq!(got, 1);
        assert_eq!(p.stats.crc_errors, 1);
    }

    #[test]
    fn unknown_id_counted() {
        let mut f = frame(&hb());
        f[7] = 0x39; // id 0x30 39 00 → unallocated
        f[8] = 0x30;
        let mut p = FrameParser::new();
        p.push(&f);
        p.push(&frame(&hb()));
        let got = count_frames(&mut p);
        assert_eq!(got, 1);
        assert_eq!(p.stats.unknown_ids, 1);
    }

    #[test]
    fn truncated_frame_waits() {
        let f = frame(&hb());
        let mut p = FrameParser::new();
        p.push(&f[..f.len() - 3]);
        assert!(p.next_frame().is_none());
        p.push(&f[f.len() - 3..]);
        assert!(p.next_frame().is_some());
    }
}
