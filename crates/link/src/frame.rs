//! MAVLink framing: v1 (0xFE) and v2 (0xFD) frames cut out of received bytes, CRC-checked with
//! the message's CRC_EXTRA and decoded into our dialect, with a counter for every refusal.
//!
//! Input: received bytes, pushed in the order they came, and how the transport delimits them
//! ([`Framing`]):
//! - [`Framing::Datagram`] (UDP): each [`FrameParser::push`] is one datagram, parsed on its
//!   own. A frame never spans datagrams: what the previous datagram left unread is dropped
//!   (counted) before the next is taken in, and a frame that the datagram's end cuts off is
//!   counted in [`FrameStats::truncated`] and dropped; the search goes on from its second byte
//!   (a bad header's length can never swallow a later frame).
//! - [`Framing::Stream`] (TCP, serial): bytes in any split; an incomplete frame waits for more.
//!   [`FrameParser::reset`] drops what is buffered when the stream is reconnected.
//!
//! Output: the good frames, in order, as `(MavHeader, MavMessage, MavlinkVersion)` from
//! [`FrameParser::next_frame`]; the raw bytes of the last one (signature included) stay
//! readable through [`FrameParser::last_frame`] until the next push.
//!
//! Contract: a candidate frame that fails — unknown incompatibility flags, an id our dialect
//! does not define, a CRC mismatch, cut off by a datagram's end — is counted by cause and the
//! search for the next start byte goes on from the candidate's **second** byte: a bad header's
//! length is never trusted, so a good frame after (or inside) a bad one is never lost (only a
//! CRC-16 collision on garbage can cost one). A CRC-valid frame of a known id whose payload
//! does not decode (e.g. an invalid enum value) is consumed whole and counted as `malformed`.
//! The search scans with an index and compacts the buffer once per push: linear time in the
//! bytes received, whatever they are. Memory: the buffer holds at most one push plus one
//! incomplete frame (≤ [`MAX_FRAME`] bytes).
//!
//! Why not `mavlink-core`'s parser (0.21): its frame decoder does the same candidate search
//! (retry from the second byte, unknown id rejected), but it is crate-private, reachable only
//! through a reader over `io::Read`, and says nothing about why a candidate was refused; ours
//! keeps the counters by cause and the datagram boundaries.

use super::dialect::MavMessage;
use mavlink_core::{MavHeader, MavlinkVersion, Message};

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
/// Incompatibility flag of a signed MAVLink 2 frame (the only one defined).
const IFLAG_SIGNED: u8 = 0x01;
/// Length of the MAVLink 2 signature block (link id, 48-bit timestamp, 48-bit signature).
const SIGNATURE_LEN: usize = 13;
/// Largest MAVLink frame (bytes): v2 header 10, payload 255, CRC 2, signature 13.
pub const MAX_FRAME: usize = 280;

/// How a transport delimits the bytes it delivers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Framing {
    /// A byte stream (TCP, serial): frames may be split across reads.
    Stream,
    /// Datagrams (UDP): each push is one datagram; a frame never spans two.
    Datagram,
}

/// What the parser saw. Every byte received is in `bytes_framed`, in `bytes_skipped` or still
/// buffered ([`FrameParser::buffered`]); every refused candidate is in exactly one of
/// `crc_errors`, `unknown_ids`, `bad_flags`, `truncated` (refused before it was a frame) or
/// `malformed` (a CRC-valid frame that does not decode).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct FrameStats {
    /// Good frames returned.
    pub frames_ok: u64,
    /// Candidates whose CRC failed (start bytes inside garbage or inside a frame of an unknown
    /// message are candidates too).
    pub crc_errors: u64,
    /// Candidates with an id our dialect does not define.
    pub unknown_ids: u64,
    /// Known id, CRC valid, but the payload does not decode (e.g. invalid enum value).
    pub malformed: u64,
    /// MAVLink 2 candidates with incompatibility flags we do not know (not 0 or signed).
    pub bad_flags: u64,
    /// Datagram framing: candidates cut off by the end of their datagram.
    pub truncated: u64,
    /// Bytes received.
    pub bytes_in: u64,
    /// Bytes of CRC-valid frames (good and malformed).
    pub bytes_framed: u64,
    /// Bytes dropped: before a start byte, the start bytes of refused candidates, what a
    /// datagram left unread, what [`FrameParser::reset`] dropped.
    pub bytes_skipped: u64,
}

/// Incremental frame parser over a reused buffer (see the module doc).
#[derive(Debug)]
pub struct FrameParser {
    framing: Framing,
    buf: Vec<u8>,
    /// Where the unread bytes start in `buf`.
    pos: usize,
    /// The last good frame's extent in `buf` (valid until the next push).
    last: (usize, usize),
    pub stats: FrameStats,
}

impl Default for FrameParser {
    fn default() -> Self {
        Self::new()
    }
}

/// A good frame as [`FrameParser::next_frame`] returns it.
pub type Frame = (MavHeader, MavMessage, MavlinkVersion);

impl FrameParser {
    /// A parser for a byte stream ([`Framing::Stream`]).
    pub fn new() -> Self {
        Self::with_framing(Framing::Stream)
    }

    /// A parser for the given framing.
    pub fn with_framing(framing: Framing) -> Self {
        Self {
            framing,
            buf: Vec::with_capacity(4096),
            pos: 0,
            last: (0, 0),
            stats: FrameStats::default(),
        }
    }

    pub fn framing(&self) -> Framing {
        self.framing
    }

    /// Bytes held for the next call (an incomplete frame of a stream).
    pub fn buffered(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// Take in received bytes: one datagram, or the next bytes of a stream. With datagram
    /// framing, what the previous datagram left unread is dropped first (counted).
    pub fn push(&mut self, bytes: &[u8]) {
        if self.framing == Framing::Datagram {
            self.drop_buffered();
        } else if self.pos > 0 {
            // Compact once per push: the rest is at most one incomplete frame.
            self.buf.drain(..self.pos);
            self.pos = 0;
        }
        self.last = (0, 0);
        self.stats.bytes_in += bytes.len() as u64;
        self.buf.extend_from_slice(bytes);
    }

    /// Drop whatever is buffered (counted in `bytes_skipped`): for a stream that was
    /// reconnected, whose old partial frame must not join the new bytes.
    pub fn reset(&mut self) {
        self.drop_buffered();
        self.last = (0, 0);
    }

    fn drop_buffered(&mut self) {
        self.stats.bytes_skipped += self.buffered() as u64;
        self.buf.clear();
        self.pos = 0;
    }

    /// The raw bytes (signature included) of the frame the last [`Self::next_frame`]
    /// returned; empty after a push or when none was returned since.
    pub fn last_frame(&self) -> &[u8] {
        &self.buf[self.last.0..self.last.1]
    }

    /// The next good frame, if one is buffered.
    pub fn next_frame(&mut self) -> Option<Frame> {
        loop {
            if !self.sync() {
                return None;
            }
            match self.layout() {
                Extent::Incomplete => return None,
                Extent::Refused => self.refuse(),
                Extent::Frame(l) => {
                    if let Some(frame) = self.take(l) {
                        return Some(frame);
                    }
                }
            }
        }
    }

    /// Skip to the first start byte (the bytes before it counted); false when none is left.
    fn sync(&mut self) -> bool {
        let rest = &self.buf[self.pos..];
        match rest.iter().position(|&b| b == STX_V1 || b == STX_V2) {
            None => {
                self.stats.bytes_skipped += rest.len() as u64;
                self.buf.clear();
                self.pos = 0;
                false
            }
            Some(s) => {
                self.stats.bytes_skipped += s as u64;
                self.pos += s;
                true
            }
        }
    }

    /// Drop a refused candidate's start byte: the search goes on from its second byte.
    fn refuse(&mut self) {
        self.pos += 1;
        self.stats.bytes_skipped += 1;
    }

    /// What the candidate at `pos` (a start byte) is, from its header.
    fn layout(&mut self) -> Extent {
        let b = &self.buf[self.pos..];
        let v2 = b[0] == STX_V2;
        let hdr_len = if v2 { 10 } else { 6 };
        if b.len() < hdr_len {
            return self.incomplete();
        }
        let flags = if v2 { b[2] } else { 0 };
        if flags & !IFLAG_SIGNED != 0 {
            tracing::debug!(flags, "MAVLink 2 candidate with unknown incompat flags");
            self.stats.bad_flags += 1;
            return Extent::Refused;
        }
        let id = if v2 {
            u32::from_le_bytes([b[7], b[8], b[9], 0])
        } else {
            b[5] as u32
        };
        if !known_id(id) {
            tracing::debug!(id, "MAVLink candidate with unknown message id");
            self.stats.unknown_ids += 1;
            return Extent::Refused;
        }
        let len = b[1] as usize;
        let signature = if flags & IFLAG_SIGNED != 0 {
            SIGNATURE_LEN
        } else {
            0
        };
        let total = hdr_len + len + 2 + signature;
        if b.len() < total {
            return self.incomplete();
        }
        Extent::Frame(Layout {
            v2,
            hdr_len,
            len,
            total,
            id,
        })
    }

    /// A candidate without all its bytes: a stream waits for more; a datagram's end cut it.
    fn incomplete(&mut self) -> Extent {
        match self.framing {
            Framing::Stream => Extent::Incomplete,
            Framing::Datagram => {
                tracing::debug!("MAVLink candidate cut off by the end of its datagram");
                self.stats.truncated += 1;
                Extent::Refused
            }
        }
    }

    /// Check and decode the complete candidate `l` at `pos`; consume it if its CRC is good and
    /// its payload decodes (else only its start byte). `None` when it is not a good frame.
    fn take(&mut self, l: Layout) -> Option<Frame> {
        let b = &self.buf[self.pos..self.pos + l.total];
        let end = l.hdr_len + l.len;
        let crc_rx = u16::from_le_bytes([b[end], b[end + 1]]);
        let crc = mavlink_core::calculate_crc(&b[1..end], MavMessage::extra_crc(l.id));
        if crc != crc_rx {
            tracing::debug!(id = l.id, "MAVLink candidate with CRC error");
            self.stats.crc_errors += 1;
            self.refuse();
            return None;
        }
        let (version, seq, sys, comp) = if l.v2 {
            (MavlinkVersion::V2, b[4], b[5], b[6])
        } else {
            (MavlinkVersion::V1, b[2], b[3], b[4])
        };
        let parsed = MavMessage::parse(version, l.id, &b[l.hdr_len..end]);
        match parsed {
            Ok(msg) => {
                let start = self.pos;
                self.pos += l.total;
                self.stats.bytes_framed += l.total as u64;
                self.stats.frames_ok += 1;
                self.last = (start, self.pos);
                let header = MavHeader {
                    system_id: sys as u32,
                    component_id: comp,
                    sequence: seq,
                };
                Some((header, msg, version))
            }
            Err(e) => {
                // A good CRC over an undecodable payload is a CRC-16 collision on garbage as
                // often as a sender's bug: its length is not trusted either, so a frame it
                // overlaps is still found (the search goes on from its second byte).
                tracing::debug!(id = l.id, error = %e, "undecodable MAVLink payload");
                self.stats.malformed += 1;
                self.refuse();
                None
            }
        }
    }
}

/// Whether our dialect defines message `id` (a CRC_EXTRA of 0 is also a valid value, so the
/// rare known id with extra 0 is confirmed by the dialect's table).
pub fn known_id(id: u32) -> bool {
    MavMessage::extra_crc(id) != 0 || MavMessage::default_message_from_id(id).is_some()
}

/// What the candidate at the read position is.
enum Extent {
    /// More bytes are needed (stream framing only).
    Incomplete,
    /// Not a frame: drop its start byte and search again (counted by cause).
    Refused,
    Frame(Layout),
}

/// A complete candidate's layout: version, header and payload lengths, total bytes (with
/// CRC and signature), message id.
#[derive(Clone, Copy)]
struct Layout {
    v2: bool,
    hdr_len: usize,
    len: usize,
    total: usize,
    id: u32,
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

    /// Every byte is framed, skipped or buffered.
    fn bytes_add_up(p: &FrameParser) {
        let s = &p.stats;
        assert_eq!(
            s.bytes_in,
            s.bytes_framed + s.bytes_skipped + p.buffered() as u64,
            "{s:?}"
        );
    }

    /// v2 header of an id no dialect defines (12345) declaring a 32-byte payload.
    const UNKNOWN_HEADER: [u8; 10] = [0xFD, 32, 0, 0, 0, 1, 1, 0x39, 0x30, 0x00];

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
        bytes_add_up(&p);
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
        bytes_add_up(&p);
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
        bytes_add_up(&p);
    }

    #[test]
    fn truncated_frame_waits_in_a_stream() {
        let f = frame(&hb());
        let mut p = FrameParser::new();
        p.push(&f[..f.len() - 3]);
        assert!(p.next_frame().is_none());
        p.push(&f[f.len() - 3..]);
        assert!(p.next_frame().is_some());
        bytes_add_up(&p);
    }

    /// The swallow case, both framings: a bad header's length never reaches the frame
    /// after it.
    #[test]
    fn a_bad_header_never_swallows_the_next_frame() {
        for framing in [Framing::Datagram, Framing::Stream] {
            let mut p = FrameParser::with_framing(framing);
            let mut got = 0;
            for _ in 0..200 {
                p.push(&UNKNOWN_HEADER);
                got += count_frames(&mut p);
                p.push(&frame(&hb()));
                got += count_frames(&mut p);
            }
            assert_eq!(got, 200, "{framing:?}: {:?}", p.stats);
            assert_eq!(p.stats.unknown_ids, 200);
            bytes_add_up(&p);
        }
    }

    /// A known id whose header claims more bytes than the frame has, and a signed-flag header
    /// with no signature: in a stream the search resumes at the next start byte after the CRC
    /// failure; in a datagram the cut candidate is counted as truncated.
    #[test]
    fn long_bad_headers_resynchronise() {
        let good = frame(&hb());
        let mut long = good.clone();
        long[1] = 200; // declared payload far longer than the frame
        let mut signed = good.clone();
        signed[2] = IFLAG_SIGNED; // signature promised, none follows
        for bad in [long, signed] {
            let mut p = FrameParser::new();
            let mut bytes = bad.clone();
            for _ in 0..20 {
                bytes.extend(&good);
            }
            p.push(&bytes);
            let got = count_frames(&mut p);
            assert!(got >= 19, "stream: {got} of 20 after {:?}", p.stats);
            bytes_add_up(&p);
            let mut p = FrameParser::with_framing(Framing::Datagram);
            p.push(&bad);
            assert_eq!(count_frames(&mut p), 0);
            assert!(p.stats.truncated + p.stats.crc_errors >= 1, "{:?}", p.stats);
            p.push(&good);
            assert_eq!(count_frames(&mut p), 1, "the next datagram is whole");
            bytes_add_up(&p);
        }
    }

    #[test]
    fn datagram_leftover_is_dropped_and_counted() {
        let f = frame(&hb());
        let mut p = FrameParser::with_framing(Framing::Datagram);
        p.push(&f[..f.len() - 3]);
        assert!(p.next_frame().is_none());
        assert_eq!(p.stats.truncated, 1);
        p.push(&f[f.len() - 3..]);
        assert!(p.next_frame().is_none(), "a frame never spans datagrams");
        p.push(&f);
        assert!(p.next_frame().is_some());
        assert_eq!(p.buffered(), 0);
        bytes_add_up(&p);
    }

    #[test]
    fn signed_frame_is_returned_with_its_signature_bytes() {
        let mut f = frame(&hb());
        f[2] = IFLAG_SIGNED;
        let end = f.len() - 2;
        let crc = mavlink_core::calculate_crc(&f[1..end], MavMessage::extra_crc(0));
        f[end..].copy_from_slice(&crc.to_le_bytes());
        f.extend([9u8; SIGNATURE_LEN]);
        let mut p = FrameParser::with_framing(Framing::Datagram);
        p.push(&f);
        assert!(p.next_frame().is_some());
        assert_eq!(p.last_frame(), &f[..]);
        p.reset();
        assert!(p.last_frame().is_empty());
    }

    /// Resynchronisation is linear: a megabyte of start bytes (each a failed candidate) is
    /// done in one pass (the old per-byte `drain(..1)` was quadratic).
    #[test]
    fn resynchronisation_is_linear() {
        for framing in [Framing::Datagram, Framing::Stream] {
            let mut p = FrameParser::with_framing(framing);
            let mut bytes = vec![STX_V2; 1 << 20];
            bytes.extend(frame(&hb()));
            let t = std::time::Instant::now();
            p.push(&bytes);
            let got = count_frames(&mut p);
            let s = t.elapsed().as_secs_f64();
            println!("{framing:?}: 1 MiB of 0xFD parsed in {:.1} ms", s * 1e3);
            assert_eq!(got, 1, "{:?}", p.stats);
            assert!(s < 5.0, "{s} s");
            bytes_add_up(&p);
        }
    }
}
