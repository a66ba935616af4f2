//! Frames out: encode domain messages with our (system, component) header and a running
//! sequence number, one datagram per message or packed several to a datagram.
//!
//! Input: [`MavMessage`]s and the header ids; output: bytes on a [`Link`]. Sent and failed
//! frames are counted (a failed send is logged at debug level, never fatal).
//!
//! Signing: with a [`Signer`] ([`Sender::with_signer`]) every frame is signed before it
//! goes out, with the signing time the loop last gave ([`Sender::set_time`], 10 µs units
//! since 2015; the signer keeps its timestamps strictly increasing whatever the clock does).
//! A frame that cannot be signed is not sent (counted in `sign_errors`).
//!
//! Recording (`mavftc run --tlog`): with a [`TlogWriter`] ([`Sender::set_tlog`]) every frame
//! handed to the link is appended to the tlog, stamped with the wall clock's UNIX µs, and the
//! loop logs the frames it received through [`Sender::log_frame`] (one writer for both
//! directions, in the order they happened).

use crate::dialect::MavMessage;
use crate::frame::encode;
use crate::signing::Signer;
use crate::tlog::{unix_time_us, TlogWriteStats, TlogWriter};
use crate::transport::Link;
use mavlink_core::MavHeader;

/// Frames out with our header and a running sequence number.
pub struct Sender {
    seq: u8,
    buf: Vec<u8>,
    /// One encoded frame while packing (reused; no allocation per flush).
    frame: Vec<u8>,
    pub sent: u64,
    pub errors: u64,
    signer: Option<Signer>,
    /// Signing time for the next frames (10 µs units since 2015).
    now: u64,
    /// Frames signed.
    pub signed: u64,
    /// Frames that could not be signed (not sent).
    pub sign_errors: u64,
    /// Every frame in and out, when recording.
    tlog: Option<TlogWriter>,
}

impl Default for Sender {
    fn default() -> Self {
        Self {
            seq: 0,
            buf: Vec::with_capacity(2048),
            frame: Vec::with_capacity(300),
            sent: 0,
            errors: 0,
            signer: None,
            now: 0,
            signed: 0,
            sign_errors: 0,
            tlog: None,
        }
    }
}

impl Sender {
    /// A sender that signs every frame with `signer` (none: unsigned, as by default).
    pub fn with_signer(signer: Option<Signer>) -> Self {
        Self {
            signer,
            ..Self::default()
        }
    }

    /// With a signer: read the wall clock for this event, sign with it from now on and return
    /// it; without: 0, and the clock is not read.
    pub fn stamp(&mut self) -> u64 {
        if self.signer.is_none() {
            return 0;
        }
        let now = super::signing::wall_timestamp();
        self.set_time(now);
        now
    }

    /// The signer, if frames are signed (to raise its time to a verified incoming frame's).
    pub fn signer_mut(&mut self) -> Option<&mut Signer> {
        self.signer.as_mut()
    }

    /// Record every frame from now on to `tlog` (None: stop recording).
    pub fn set_tlog(&mut self, tlog: Option<TlogWriter>) {
        self.tlog = tlog;
    }

    /// The wall clock's UNIX µs for this event when recording (else 0, the clock not read).
    pub fn tlog_time_us(&self) -> u64 {
        if self.tlog.is_some() {
            unix_time_us()
        } else {
            0
        }
    }

    /// Append one frame (received or sent) to the tlog, if recording; an error is counted by
    /// the writer, never fatal.
    pub fn log_frame(&mut self, unix_us: u64, frame: &[u8]) {
        if let Some(w) = self.tlog.as_mut() {
            let _ = w.write_record(unix_us, frame);
        }
    }

    /// Flush the tlog and say what it holds (None when not recording).
    pub fn finish_tlog(&mut self) -> Option<TlogWriteStats> {
        let w = self.tlog.as_mut()?;
        let _ = w.flush();
        Some(w.stats().clone())
    }

    /// The signing time of the frames sent from now on (10 µs units since 2015).
    pub fn set_time(&mut self, now: u64) {
        self.now = now;
    }

    /// Sign the frame just encoded (all of `buf`, or of `frame` while packing); false when
    /// it cannot be signed (counted; the caller does not send it).
    fn sign_tail(&mut self, in_buf: bool) -> bool {
        let Some(signer) = self.signer.as_mut() else {
            return true;
        };
        let frame = if in_buf {
            &mut self.buf
        } else {
            &mut self.frame
        };
        match signer.sign_in_place(frame, self.now) {
            Ok(_) => {
                self.signed += 1;
                true
            }
            Err(e) => {
                self.sign_errors += 1;
                tracing::debug!("cannot sign a frame: {e}");
                false
            }
        }
    }

    /// Encode and send one message.
    pub async fn send_one(&mut self, link: &mut Link, ids: (u8, u8), m: &MavMessage) {
        self.buf.clear();
        encode(
            MavHeader {
                system_id: ids.0 as u32,
                component_id: ids.1,
                sequence: self.seq,
            },
            m,
            &mut self.buf,
        );
        self.seq = self.seq.wrapping_add(1);
        if !self.sign_tail(true) {
            return;
        }
        if let Some(w) = self.tlog.as_mut() {
            let _ = w.write_record(unix_time_us(), &self.buf);
        }
        match link.send(&self.buf).await {
            Ok(()) => self.sent += 1,
            Err(e) => {
                self.errors += 1;
                tracing::debug!("send failed: {e}");
            }
        }
    }

    pub async fn flush(&mut self, link: &mut Link, ids: (u8, u8), msgs: &mut Vec<MavMessage>) {
        for m in msgs.drain(..) {
            self.send_one(link, ids, &m).await;
        }
    }

    /// Send `msgs` packed several frames to a datagram (at most [`PACK_BYTES`] each), as PX4
    /// and mavlink-router do on UDP: one system call per step instead of one per message.
    pub async fn flush_packed(
        &mut self,
        link: &mut Link,
        ids: (u8, u8),
        msgs: &mut Vec<MavMessage>,
    ) {
        self.buf.clear();
        let mut frames = 0u64;
        for m in msgs.drain(..) {
            self.frame.clear();
            encode(
                MavHeader {
                    system_id: ids.0 as u32,
                    component_id: ids.1,
                    sequence: self.seq,
                },
                &m,
                &mut self.frame,
            );
            self.seq = self.seq.wrapping_add(1);
            if !self.sign_tail(false) {
                continue;
            }
            if let Some(w) = self.tlog.as_mut() {
                let _ = w.write_record(unix_time_us(), &self.frame);
            }
            if !self.buf.is_empty() && self.buf.len() + self.frame.len() > PACK_BYTES {
                self.send_buf(link, frames).await;
                frames = 0;
            }
            self.buf.extend_from_slice(&self.frame);
            frames += 1;
        }
        if frames > 0 {
            self.send_buf(link, frames).await;
        }
    }

    async fn send_buf(&mut self, link: &mut Link, frames: u64) {
        match link.send(&self.buf).await {
            Ok(()) => self.sent += frames,
            Err(e) => {
                self.errors += frames;
                tracing::debug!("send failed: {e}");
            }
        }
        self.buf.clear();
    }
}

/// Largest datagram [`Sender::flush_packed`] builds (bytes): under a 1500-byte Ethernet MTU
/// with IP and UDP headers.
pub const PACK_BYTES: usize = 1400;
