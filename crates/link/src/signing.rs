//! MAVLink 2 message signing (<https://mavlink.io/en/guide/message_signing.html>): the
//! signature of outgoing frames and the verification of incoming ones, with the timestamp
//! rules per (system, component, link id) stream. Pure: no clock (every timestamp is passed
//! in), no I/O except [`SigningKey::from_file`].
//!
//! Wire format. A signed frame is a MAVLink 2 frame whose incompatibility flags carry
//! [`INCOMPAT_SIGNED`] (0x01) — the flag is part of the header the CRC covers — followed by a
//! [`SIGNATURE_LEN`]-byte (13) block: link id (1 byte), timestamp (6 bytes, little endian),
//! signature (6 bytes). The signature is the first 48 bits of
//! `SHA-256(secret_key(32) ‖ header(10) ‖ payload ‖ CRC(2) ‖ link_id(1) ‖ timestamp(6))`.
//!
//! Timestamps: 48-bit unsigned, in units of 10 µs since 2015-01-01 00:00:00 UTC
//! ([`timestamp_from_unix_us`] converts a Unix time; [`TIMESTAMP_MAX`] is the largest).
//!
//! - Outgoing ([`Signer`]): each frame gets a timestamp strictly greater than the previous one
//!   of the signer (`max(now, last + 1)`), so a stalled or stepped-back clock never repeats a
//!   timestamp; [`Signer::observe`] raises the signer's time to a verified incoming timestamp
//!   as the specification asks of a system without a reliable clock.
//! - Incoming ([`Verifier`]): a signed frame is accepted when its signature matches and its
//!   timestamp is strictly greater than the last accepted one of its stream; a stream not seen
//!   before is accepted when its timestamp is at most [`NEW_STREAM_WINDOW`] (one minute, as
//!   the specification and pymavlink use) behind the local reference `max(now, latest accepted
//!   timestamp)`. The stream table is only written after a valid signature, so frames without
//!   the key cannot fill or poison it; it holds at most [`MAX_STREAMS`] streams (the least
//!   recently accepted one is dropped beyond that, counted).
//! - Unsigned frames (MAVLink 1, or MAVLink 2 without the flag) are accepted when signing is
//!   not required; when it is, only the ids of [`UNSIGNED_ALLOWED`] pass (RADIO_STATUS, which
//!   the specification names: radios inject it and cannot sign). A signed frame with a wrong
//!   signature or timestamp is refused whether or not signing is required.
//!
//! Every verdict is counted in [`SigningStats`]; refusals carry their cause ([`Refusal`]).
//!
//! Key files ([`SigningKey::from_file`]): either exactly 32 raw bytes, or the key as 64
//! hexadecimal characters (surrounding whitespace ignored). MAVProxy's `signing setup
//! PASSPHRASE` key is SHA-256 of the passphrase ([`SigningKey::from_passphrase`]).

use crate::dialect::MavMessage;
use mavlink_core::Message;
use sha2::{Digest, Sha256};
use std::path::Path;

/// Incompatibility flag of a signed MAVLink 2 frame.
pub const INCOMPAT_SIGNED: u8 = 0x01;
/// Bytes of the signature block (link id 1, timestamp 6, signature 6).
pub const SIGNATURE_LEN: usize = 13;
/// Bytes of a secret key.
pub const KEY_LEN: usize = 32;
/// The signing epoch, 2015-01-01 00:00:00 UTC, in Unix seconds.
pub const EPOCH_UNIX_S: u64 = 1_420_070_400;
/// The largest timestamp (48 bits, 10 µs units).
pub const TIMESTAMP_MAX: u64 = (1 << 48) - 1;
/// How far (10 µs units; 6 000 000 = 60 s) the first timestamp of a new stream may be behind
/// the local reference time and still be accepted.
pub const NEW_STREAM_WINDOW: u64 = 6_000_000;
/// Streams (system, component, link id) whose last timestamp the verifier keeps.
pub const MAX_STREAMS: usize = 256;
/// Message ids accepted unsigned even when signing is required: RADIO_STATUS (109), which
/// the specification allows because radios insert it without the key.
pub const UNSIGNED_ALLOWED: &[u32] = &[109];

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
const V2_HEADER: usize = 10;

/// A 32-byte MAVLink 2 secret key. Its `Debug` form never shows the key.
#[derive(Clone, PartialEq, Eq)]
pub struct SigningKey([u8; KEY_LEN]);

impl std::fmt::Debug for SigningKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SigningKey(..)")
    }
}

/// Why a key could not be read.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    #[error("cannot read signing key file {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("signing key must be 32 raw bytes or 64 hexadecimal characters, got {0} bytes")]
    Format(usize),
}

impl SigningKey {
    pub fn from_bytes(key: [u8; KEY_LEN]) -> Self {
        Self(key)
    }

    /// SHA-256 of the passphrase, as MAVProxy's `signing setup PASSPHRASE` makes it.
    pub fn from_passphrase(passphrase: &str) -> Self {
        Self(Sha256::digest(passphrase.as_bytes()).into())
    }

    /// A key file's content: exactly 32 raw bytes, or 64 hex digits with optional whitespace
    /// around them.
    pub fn parse(content: &[u8]) -> Result<Self, KeyError> {
        if let Ok(raw) = <[u8; KEY_LEN]>::try_from(content) {
            return Ok(Self(raw));
        }
        let text = content.trim_ascii();
        if text.len() != 2 * KEY_LEN {
            return Err(KeyError::Format(content.len()));
        }
        let mut key = [0u8; KEY_LEN];
        for (k, pair) in key.iter_mut().zip(text.chunks_exact(2)) {
            let (Some(hi), Some(lo)) = (hex_digit(pair[0]), hex_digit(pair[1])) else {
                return Err(KeyError::Format(content.len()));
            };
            *k = (hi << 4) | lo;
        }
        Ok(Self(key))
    }

    /// The key in the file at `path` (see [`SigningKey::parse`]).
    pub fn from_file(path: &Path) -> Result<Self, KeyError> {
        let content = std::fs::read(path).map_err(|source| KeyError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&content)
    }

    /// The signature block of `frame` — a complete MAVLink 2 frame without signature whose
    /// incompatibility flags already carry [`INCOMPAT_SIGNED`] and whose CRC covers them — for
    /// `link_id` and `timestamp` (10 µs units since 2015, ≤ [`TIMESTAMP_MAX`]).
    pub fn sign(
        &self,
        frame: &[u8],
        link_id: u8,
        timestamp: u64,
    ) -> Result<[u8; SIGNATURE_LEN], SignError> {
        let len = v2_frame_len(frame).ok_or(SignError::NotV2Frame)?;
        if frame.len() != len {
            return Err(SignError::Length {
                expected: len,
                got: frame.len(),
            });
        }
        if frame[2] & INCOMPAT_SIGNED == 0 {
            return Err(SignError::FlagNotSet);
        }
        if timestamp > TIMESTAMP_MAX {
            return Err(SignError::TimestampRange(timestamp));
        }
        Ok(self.block(frame, link_id, timestamp))
    }

    /// The signature block, inputs already checked.
    fn block(&self, frame: &[u8], link_id: u8, timestamp: u64) -> [u8; SIGNATURE_LEN] {
        let mut block = [0u8; SIGNATURE_LEN];
        block[0] = link_id;
        block[1..7].copy_from_slice(&timestamp.to_le_bytes()[..6]);
        let sig = self.digest48(frame, &block[..7]);
        block[7..].copy_from_slice(&sig);
        block
    }

    /// First 48 bits of SHA-256(key ‖ frame ‖ link id and timestamp).
    fn digest48(&self, frame: &[u8], link_and_ts: &[u8]) -> [u8; 6] {
        let mut h = Sha256::new();
        h.update(self.0);
        h.update(frame);
        h.update(link_and_ts);
        let d = h.finalize();
        let mut out = [0u8; 6];
        out.copy_from_slice(&d[..6]);
        out
    }
}

fn hex_digit(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

/// Length of the MAVLink 2 frame (without signature) that `frame` starts with, from its
/// header; `None` if it does not start with a MAVLink 2 header.
fn v2_frame_len(frame: &[u8]) -> Option<usize> {
    if frame.len() < V2_HEADER || frame[0] != STX_V2 {
        return None;
    }
    Some(V2_HEADER + frame[1] as usize + 2)
}

/// Why a frame could not be signed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SignError {
    #[error("not a MAVLink 2 frame")]
    NotV2Frame,
    #[error("frame length {got} does not match its header ({expected} bytes without signature)")]
    Length { expected: usize, got: usize },
    #[error("the frame's incompatibility flags do not carry the signed flag")]
    FlagNotSet,
    #[error("signing timestamp {0} exceeds 48 bits")]
    TimestampRange(u64),
    #[error("signing timestamps exhausted (48 bits)")]
    TimestampExhausted,
}

/// Signs outgoing frames on one link with strictly increasing timestamps.
#[derive(Debug, Clone)]
pub struct Signer {
    key: SigningKey,
    link_id: u8,
    /// Timestamp of the last signed frame (10 µs units since 2015); `None` before the first.
    last: Option<u64>,
}

impl Signer {
    pub fn new(key: SigningKey, link_id: u8) -> Self {
        Self {
            key,
            link_id,
            last: None,
        }
    }

    /// The timestamp of the last signed frame or observed incoming one.
    pub fn last_timestamp(&self) -> Option<u64> {
        self.last
    }

    /// Raises the signer's time to a verified incoming `timestamp` (never lowers it).
    pub fn observe(&mut self, timestamp: u64) {
        let t = timestamp.min(TIMESTAMP_MAX);
        self.last = Some(self.last.map_or(t, |l| l.max(t)));
    }

    /// Signs the MAVLink 2 frame `frame` (complete, unsigned, as an encoder wrote it) in
    /// place: sets [`INCOMPAT_SIGNED`], recomputes the CRC with the message's CRC_EXTRA from
    /// our dialect, appends the signature block. `now` is the local time (10 µs units since
    /// 2015); the timestamp used, `max(now, last + 1)`, is returned.
    pub fn sign_in_place(&mut self, frame: &mut Vec<u8>, now: u64) -> Result<u64, SignError> {
        let len = v2_frame_len(frame).ok_or(SignError::NotV2Frame)?;
        if frame.len() != len {
            return Err(SignError::Length {
                expected: len,
                got: frame.len(),
            });
        }
        let ts = match self.last {
            Some(TIMESTAMP_MAX) => return Err(SignError::TimestampExhausted),
            Some(l) => now.min(TIMESTAMP_MAX).max(l + 1),
            None => now.min(TIMESTAMP_MAX),
        };
        frame[2] |= INCOMPAT_SIGNED;
        let id = u32::from_le_bytes([frame[7], frame[8], frame[9], 0]);
        let end = len - 2;
        let crc =
            mavlink_core::calculate_crc(&frame[1..end], <MavMessage as Message>::extra_crc(id));
        frame[end..].copy_from_slice(&crc.to_le_bytes());
        let block = self.key.block(frame, self.link_id, ts);
        frame.extend_from_slice(&block);
        self.last = Some(ts);
        Ok(ts)
    }
}

/// Why an incoming frame was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    #[error("unsigned frame (message {msg_id}) while signing is required")]
    Unsigned { msg_id: u32 },
    #[error("signed frame whose length does not match its header")]
    Malformed,
    #[error("wrong signature")]
    BadSignature,
    #[error("timestamp {timestamp} not after the stream's last {last} (replay)")]
    Replayed { timestamp: u64, last: u64 },
    #[error("new stream's timestamp {timestamp} more than a minute behind {reference}")]
    StaleNewStream { timestamp: u64, reference: u64 },
}

/// What was accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Accepted {
    /// A correctly signed frame, with its link id and timestamp.
    Signed { link_id: u8, timestamp: u64 },
    /// An unsigned frame; `listed` when it passed only because its id is in
    /// [`UNSIGNED_ALLOWED`] while signing is required.
    Unsigned { listed: bool },
}

/// Counters of the verifier's verdicts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SigningStats {
    pub signed_ok: u64,
    pub unsigned_accepted: u64,
    /// Unsigned frames accepted while signing is required because their id is listed.
    pub unsigned_listed: u64,
    pub refused_unsigned: u64,
    pub refused_malformed: u64,
    pub bad_signature: u64,
    pub replayed: u64,
    pub stale_new_stream: u64,
    /// Streams dropped from the full table (the least recently accepted).
    pub streams_evicted: u64,
}

/// One (system, component, link id) stream's last accepted timestamp.
#[derive(Debug, Clone, Copy)]
struct Stream {
    key: (u8, u8, u8),
    last: u64,
    /// Order of the last acceptance, for eviction.
    used: u64,
}

/// Checks incoming frames against a key and the timestamp rules (module docs).
#[derive(Debug, Clone)]
pub struct Verifier {
    key: SigningKey,
    require: bool,
    streams: Vec<Stream>,
    /// Largest accepted timestamp.
    latest: u64,
    accepted: u64,
    pub stats: SigningStats,
}

impl Verifier {
    /// `require`: refuse unsigned frames except [`UNSIGNED_ALLOWED`].
    pub fn new(key: SigningKey, require: bool) -> Self {
        Self {
            key,
            require,
            streams: Vec::new(),
            latest: 0,
            accepted: 0,
            stats: SigningStats::default(),
        }
    }

    /// The largest timestamp accepted so far (0 before any).
    pub fn latest_timestamp(&self) -> u64 {
        self.latest
    }

    /// The verdict on `frame`, one complete frame (v1, or v2 with its signature block if
    /// flagged) whose CRC the framer has checked; `now` is the local time (10 µs units since
    /// 2015, 0 if unknown). Counted in [`Verifier::stats`].
    pub fn check(&mut self, frame: &[u8], now: u64) -> Result<Accepted, Refusal> {
        let r = self.verdict(frame, now);
        let s = &mut self.stats;
        match r {
            Ok(Accepted::Signed { .. }) => s.signed_ok += 1,
            Ok(Accepted::Unsigned { listed: false }) => s.unsigned_accepted += 1,
            Ok(Accepted::Unsigned { listed: true }) => s.unsigned_listed += 1,
            Err(Refusal::Unsigned { .. }) => s.refused_unsigned += 1,
            Err(Refusal::Malformed) => s.refused_malformed += 1,
            Err(Refusal::BadSignature) => s.bad_signature += 1,
            Err(Refusal::Replayed { .. }) => s.replayed += 1,
            Err(Refusal::StaleNewStream { .. }) => s.stale_new_stream += 1,
        }
        r
    }

    fn verdict(&mut self, frame: &[u8], now: u64) -> Result<Accepted, Refusal> {
        let signed =
            frame.len() >= V2_HEADER && frame[0] == STX_V2 && frame[2] & INCOMPAT_SIGNED != 0;
        if !signed {
            let msg_id = match frame {
                [STX_V1, _, _, _, _, id, ..] => *id as u32,
                [STX_V2, _, _, _, _, _, _, a, b, c, ..] => u32::from_le_bytes([*a, *b, *c, 0]),
                _ => return Err(Refusal::Malformed),
            };
            return match (self.require, UNSIGNED_ALLOWED.contains(&msg_id)) {
                (false, _) => Ok(Accepted::Unsigned { listed: false }),
                (true, true) => Ok(Accepted::Unsigned { listed: true }),
                (true, false) => Err(Refusal::Unsigned { msg_id }),
            };
        }
        let body = V2_HEADER + frame[1] as usize + 2;
        if frame.len() != body + SIGNATURE_LEN {
            return Err(Refusal::Malformed);
        }
        let (unsigned, block) = frame.split_at(body);
        let expect = self.key.digest48(unsigned, &block[..7]);
        // Compare without an early exit, so timing does not tell how many bytes matched.
        if expect
            .iter()
            .zip(&block[7..])
            .fold(0u8, |a, (x, y)| a | (x ^ y))
            != 0
        {
            return Err(Refusal::BadSignature);
        }
        let link_id = block[0];
        let mut ts = [0u8; 8];
        ts[..6].copy_from_slice(&block[1..7]);
        let timestamp = u64::from_le_bytes(ts);
        self.admit((frame[5], frame[6], link_id), timestamp, now)?;
        Ok(Accepted::Signed { link_id, timestamp })
    }

    /// The timestamp rules for a correctly signed frame of stream `key`; records it if kept.
    fn admit(&mut self, key: (u8, u8, u8), timestamp: u64, now: u64) -> Result<(), Refusal> {
        self.accepted += 1;
        let used = self.accepted;
        if let Some(s) = self.streams.iter_mut().find(|s| s.key == key) {
            if timestamp <= s.last {
                return Err(Refusal::Replayed {
                    timestamp,
                    last: s.last,
                });
            }
            s.last = timestamp;
            s.used = used;
        } else {
            let reference = now.max(self.latest);
            if timestamp.saturating_add(NEW_STREAM_WINDOW) < reference {
                return Err(Refusal::StaleNewStream {
                    timestamp,
                    reference,
                });
            }
            if self.streams.len() >= MAX_STREAMS {
                if let Some(i) = (0..self.streams.len()).min_by_key(|&i| self.streams[i].used) {
                    self.streams.swap_remove(i);
                    self.stats.streams_evicted += 1;
                }
            }
            self.streams.push(Stream {
                key,
                last: timestamp,
                used,
            });
        }
        self.latest = self.latest.max(timestamp);
        Ok(())
    }
}

/// The signing timestamp (10 µs units since 2015-01-01 UTC) of a Unix time in µs; 0 before
/// the epoch, [`TIMESTAMP_MAX`] past the 48-bit range.
pub fn timestamp_from_unix_us(unix_us: u64) -> u64 {
    (unix_us.saturating_sub(EPOCH_UNIX_S * 1_000_000) / 10).min(TIMESTAMP_MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One pymavlink vector of `tests/python/fixtures/signing_vectors.txt`.
    struct Vector {
        name: String,
        key: SigningKey,
        link_id: u8,
        timestamp: u64,
        unsigned: Vec<u8>,
        signed: Vec<u8>,
    }

    fn unhex(s: &str) -> Vec<u8> {
        (0..s.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
            .collect()
    }

    fn vectors() -> Vec<Vector> {
        let text = include_str!("../../../tests/python/fixtures/signing_vectors.txt");
        let v: Vec<Vector> = text
            .lines()
            .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
            .map(|l| {
                let f: Vec<&str> = l.split_whitespace().collect();
                assert_eq!(f.len(), 6, "{l}");
                Vector {
                    name: f[0].to_string(),
                    key: SigningKey::parse(f[1].as_bytes()).unwrap(),
                    link_id: f[2].parse().unwrap(),
                    timestamp: f[3].parse().unwrap(),
                    unsigned: unhex(f[4]),
                    signed: unhex(f[5]),
                }
            })
            .collect();
        assert!(v.len() >= 6);
        v
    }

    #[test]
    fn signature_blocks_match_pymavlink() {
        for v in vectors() {
            let n = v.signed.len() - SIGNATURE_LEN;
            let block = v.key.sign(&v.signed[..n], v.link_id, v.timestamp).unwrap();
            assert_eq!(&block[..], &v.signed[n..], "{}", v.name);
        }
    }

    #[test]
    fn signing_an_unsigned_frame_gives_pymavlinks_bytes() {
        for v in vectors() {
            let mut s = Signer::new(v.key.clone(), v.link_id);
            let mut f = v.unsigned.clone();
            assert_eq!(s.sign_in_place(&mut f, v.timestamp), Ok(v.timestamp));
            assert_eq!(f, v.signed, "{}", v.name);
        }
    }

    #[test]
    fn pymavlink_frames_verify_then_replays_are_refused() {
        for v in vectors() {
            let mut ver = Verifier::new(v.key.clone(), true);
            let ok = Accepted::Signed {
                link_id: v.link_id,
                timestamp: v.timestamp,
            };
            assert_eq!(ver.check(&v.signed, v.timestamp), Ok(ok), "{}", v.name);
            assert!(
                matches!(
                    ver.check(&v.signed, v.timestamp),
                    Err(Refusal::Replayed { .. })
                ),
                "{}",
                v.name
            );
            assert_eq!(ver.stats.signed_ok, 1);
            assert_eq!(ver.stats.replayed, 1);
        }
    }

    #[test]
    fn tampered_frames_and_wrong_keys_are_refused() {
        for v in vectors() {
            for i in 0..v.signed.len() {
                let mut f = v.signed.clone();
                f[i] ^= 0x40;
                let mut ver = Verifier::new(v.key.clone(), false);
                let r = ver.check(&f, v.timestamp);
                assert!(r.is_err(), "{} byte {i} flipped: {r:?}", v.name);
            }
            let mut ver = Verifier::new(SigningKey::from_passphrase("other"), false);
            assert_eq!(
                ver.check(&v.signed, v.timestamp),
                Err(Refusal::BadSignature)
            );
            assert_eq!(ver.stats.bad_signature, 1);
        }
    }

    #[test]
    fn a_bad_signature_does_not_advance_the_stream() {
        let v = &vectors()[0];
        let mut ver = Verifier::new(v.key.clone(), true);
        let n = v.signed.len();
        let mut forged = v.signed.clone();
        // A far-future timestamp without the key: refused, and the real frame still passes.
        forged[n - 7] = 0xFF;
        assert_eq!(ver.check(&forged, 0), Err(Refusal::BadSignature));
        assert!(ver.check(&v.signed, v.timestamp).is_ok());
    }

    #[test]
    fn new_streams_are_accepted_within_one_minute() {
        let v = &vectors()[0];
        let ts = v.timestamp;
        let mut ver = Verifier::new(v.key.clone(), true);
        assert_eq!(
            ver.check(&v.signed, ts + NEW_STREAM_WINDOW + 1),
            Err(Refusal::StaleNewStream {
                timestamp: ts,
                reference: ts + NEW_STREAM_WINDOW + 1
            })
        );
        assert!(ver.check(&v.signed, ts + NEW_STREAM_WINDOW).is_ok());
        // Our own later timestamps raise the reference for new streams too.
        let mut s = Signer::new(v.key.clone(), 9);
        let mut ver = Verifier::new(v.key.clone(), true);
        let mut later = v.unsigned.clone();
        s.sign_in_place(&mut later, ts + 2 * NEW_STREAM_WINDOW)
            .unwrap();
        assert!(ver.check(&later, 0).is_ok());
        assert!(matches!(
            ver.check(&v.signed, 0),
            Err(Refusal::StaleNewStream { .. })
        ));
    }

    #[test]
    fn streams_are_per_system_component_and_link() {
        let v = &vectors()[0];
        let mut ver = Verifier::new(v.key.clone(), true);
        let t = v.timestamp;
        for (link, sys, comp) in [(0, 1, 1), (1, 1, 1), (0, 2, 1), (0, 1, 2)] {
            let mut f = v.unsigned.clone();
            f[5] = sys;
            f[6] = comp;
            Signer::new(v.key.clone(), link)
                .sign_in_place(&mut f, t)
                .unwrap();
            assert!(ver.check(&f, t).is_ok(), "stream {link} {sys} {comp}");
        }
        // Fill the table: the least recently used stream is dropped, counted.
        for i in 0..MAX_STREAMS {
            let mut f = v.unsigned.clone();
            f[5] = 100 + (i / 200) as u8;
            f[6] = (i % 200) as u8;
            Signer::new(v.key.clone(), 50)
                .sign_in_place(&mut f, t)
                .unwrap();
            assert!(ver.check(&f, t).is_ok());
        }
        assert_eq!(ver.stats.streams_evicted, 4);
        assert!(ver.streams.len() <= MAX_STREAMS);
    }

    #[test]
    fn unsigned_frames_follow_require_and_the_allowed_list() {
        let vs = vectors();
        let hb = &vs.iter().find(|v| v.name == "heartbeat").unwrap().unsigned;
        let radio = &vs
            .iter()
            .find(|v| v.name == "radio_status")
            .unwrap()
            .unsigned;
        let key = vs[0].key.clone();
        let mut open = Verifier::new(key.clone(), false);
        assert_eq!(open.check(hb, 0), Ok(Accepted::Unsigned { listed: false }));
        let mut req = Verifier::new(key, true);
        assert_eq!(req.check(hb, 0), Err(Refusal::Unsigned { msg_id: 0 }));
        assert_eq!(req.check(radio, 0), Ok(Accepted::Unsigned { listed: true }));
        // MAVLink 1 (cannot be signed): a v1 HEARTBEAT.
        let v1 = [0xFE, 9, 0, 1, 1, 0, 0, 0, 0, 0, 1, 12, 0x81, 4, 3, 0, 0];
        assert_eq!(req.check(&v1, 0), Err(Refusal::Unsigned { msg_id: 0 }));
        assert_eq!(req.check(&[0xFD, 1], 0), Err(Refusal::Malformed));
        let s = req.stats;
        assert_eq!(
            (s.refused_unsigned, s.unsigned_listed, s.refused_malformed),
            (2, 1, 1)
        );
    }

    #[test]
    fn signer_timestamps_strictly_increase() {
        let v = &vectors()[0];
        let mut s = Signer::new(v.key.clone(), 0);
        let mut ts = Vec::new();
        for now in [1000, 1000, 999, 5000, 10] {
            let mut f = v.unsigned.clone();
            ts.push(s.sign_in_place(&mut f, now).unwrap());
        }
        assert_eq!(ts, [1000, 1001, 1002, 5000, 5001]);
        s.observe(9000);
        s.observe(10);
        let mut f = v.unsigned.clone();
        assert_eq!(s.sign_in_place(&mut f, 0), Ok(9001));
        s.observe(TIMESTAMP_MAX);
        let mut f = v.unsigned.clone();
        assert_eq!(
            s.sign_in_place(&mut f, 0),
            Err(SignError::TimestampExhausted)
        );
        let mut short = v.unsigned[..5].to_vec();
        assert_eq!(s.sign_in_place(&mut short, 0), Err(SignError::NotV2Frame));
        let unsigned = &v.unsigned;
        assert_eq!(v.key.sign(unsigned, 0, 1), Err(SignError::FlagNotSet));
    }

    #[test]
    fn our_encoder_plus_signer_verifies() {
        use crate::dialect::*;
        let msg = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        });
        let h = mavlink_core::MavHeader {
            system_id: 1,
            component_id: 191,
            sequence: 4,
        };
        let mut f = Vec::new();
        mavlink_core::write_v2_msg(&mut f, h, &msg).unwrap();
        let key = SigningKey::from_bytes([7; 32]);
        let t = timestamp_from_unix_us(1_767_225_600_000_000);
        Signer::new(key.clone(), 3)
            .sign_in_place(&mut f, t)
            .unwrap();
        // Still a valid frame: CRC over the flagged header, payload decodes.
        let end = V2_HEADER + f[1] as usize;
        let crc = mavlink_core::calculate_crc(&f[1..end], MavMessage::extra_crc(0));
        assert_eq!(crc.to_le_bytes(), [f[end], f[end + 1]]);
        let back = MavMessage::parse(mavlink_core::MavlinkVersion::V2, 0, &f[V2_HEADER..end]);
        assert_eq!(back.unwrap(), msg);
        assert!(Verifier::new(key, true).check(&f, t).is_ok());
    }

    #[test]
    fn key_files_raw_and_hex() {
        let pass = SigningKey::from_passphrase("mavftc signing test");
        assert_eq!(pass, vectors()[0].key);
        let raw: [u8; 32] = core::array::from_fn(|i| i as u8);
        assert_eq!(
            SigningKey::parse(&raw).unwrap(),
            SigningKey::from_bytes(raw)
        );
        let hex: String = raw.iter().map(|b| format!("{b:02X}")).collect();
        let text = format!("  {hex}\n");
        assert_eq!(
            SigningKey::parse(text.as_bytes()).unwrap(),
            SigningKey::from_bytes(raw)
        );
        assert!(matches!(
            SigningKey::parse(&raw[..31]),
            Err(KeyError::Format(31))
        ));
        let bad = format!("{}zz", &hex[..62]);
        assert!(SigningKey::parse(bad.as_bytes()).is_err());
        let dir = std::env::temp_dir().join(format!("mavftc-key-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("key");
        std::fs::write(&p, raw).unwrap();
        assert_eq!(
            SigningKey::from_file(&p).unwrap(),
            SigningKey::from_bytes(raw)
        );
        assert!(SigningKey::from_file(&dir.join("missing")).is_err());
        assert_eq!(format!("{pass:?}"), "SigningKey(..)");
    }

    #[test]
    fn unix_time_conversion() {
        // 2026-01-01 00:00 UTC, as the fixture's generator computes it.
        assert_eq!(
            timestamp_from_unix_us(1_767_225_600_000_000),
            34_715_520_000_000
        );
        assert_eq!(timestamp_from_unix_us(0), 0);
        assert_eq!(timestamp_from_unix_us(u64::MAX), TIMESTAMP_MAX);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]
        /// Any bytes: a verdict, never a panic; never accepted as signed without the key.
        #[test]
        fn arbitrary_bytes_never_panic(mut bytes in proptest::collection::vec(0u8..=255, 0..300),
                                       signed_v2 in proptest::bool::ANY, now in 0u64..=u64::MAX) {
            if signed_v2 && bytes.len() > 3 {
                bytes[0] = STX_V2;
                bytes[2] |= INCOMPAT_SIGNED;
            }
            let mut ver = Verifier::new(SigningKey::from_bytes([1; 32]), true);
            let r = ver.check(&bytes, now);
            let signed = matches!(r, Ok(Accepted::Signed { .. }));
            proptest::prop_assert!(!signed, "accepted as signed: {:?}", r);
        }
    }
}
