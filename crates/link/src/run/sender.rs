//! Frames out: encode domain messages with our (system, component) header and a running
//! sequence number, one datagram per message or packed several to a datagram.
//!
//! Input: [`MavMessage`]s and the header ids; output: bytes on a [`Link`]. Sent and failed
//! frames are counted (a failed send is logged at debug level, never fatal).

use crate::dialect::MavMessage;
use crate::frame::encode;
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
}

impl Default for Sender {
    fn default() -> Self {
        Self {
            seq: 0,
            buf: Vec::with_capacity(2048),
            frame: Vec::with_capacity(300),
            sent: 0,
            errors: 0,
        }
    }
}

impl Sender {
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
        let mut frame = std::mem::take(&mut self.frame);
        for m in msgs.drain(..) {
            frame.clear();
            encode(
                MavHeader {
                    system_id: ids.0 as u32,
                    component_id: ids.1,
                    sequence: self.seq,
                },
                &m,
                &mut frame,
            );
            self.seq = self.seq.wrapping_add(1);
            if !self.buf.is_empty() && self.buf.len() + frame.len() > PACK_BYTES {
                self.send_buf(link, frames).await;
                frames = 0;
            }
            self.buf.extend_from_slice(&frame);
            frames += 1;
        }
        if frames > 0 {
            self.send_buf(link, frames).await;
        }
        self.frame = frame;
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
