//! The stream requests: MAV_CMD_SET_MESSAGE_INTERVAL for HIGHRES_IMU, ATTITUDE,
//! SERVO_OUTPUT_RAW and ATTITUDE_TARGET at `stream_rate_hz` (Hz).
//!
//! Each stream is asked once a second until ACKed, at most 3 times; an ACK (which does not
//! name the message) settles the oldest unsettled request. A new target (system, component)
//! starts every request again.

use crate::dialect::MavMessage;
use crate::mapping::{self, ids};

/// Most tries per stream.
const MAX_TRIES: u32 = 3;
/// Time between tries of one stream (s).
const RETRY_S: f64 = 1.0;

#[derive(Debug, Clone, Copy)]
struct Request {
    id: u32,
    tries: u32,
    last_try_s: f64,
    acked: Option<bool>,
}

/// The requests of the four streams and whom they went to.
#[derive(Debug, Clone)]
pub struct Streams {
    requests: Vec<Request>,
    target: Option<(u8, u8)>,
}

impl Default for Streams {
    fn default() -> Self {
        let requests = [
            ids::HIGHRES_IMU,
            ids::ATTITUDE,
            ids::SERVO_OUTPUT_RAW,
            ids::ATTITUDE_TARGET,
        ]
        .iter()
        .map(|&id| Request {
            id,
            tries: 0,
            last_try_s: f64::NEG_INFINITY,
            acked: None,
        })
        .collect();
        Self {
            requests,
            target: None,
        }
    }
}

impl Streams {
    /// An ACK with MAV_RESULT `result`: whether it was accepted, None if nothing was pending.
    pub fn on_ack(&mut self, result: u8) -> Option<bool> {
        let s = self
            .requests
            .iter_mut()
            .find(|s| s.acked.is_none() && s.tries > 0)?;
        let ok = result == ids::RESULT_ACCEPTED;
        s.acked = Some(ok);
        Some(ok)
    }

    /// The requests due at `now_s` (s) to `target` at `rate_hz`.
    pub fn request(
        &mut self,
        now_s: f64,
        target: (u8, u8),
        rate_hz: f64,
        out: &mut Vec<MavMessage>,
    ) {
        if self.target != Some(target) {
            *self = Self {
                target: Some(target),
                ..Self::default()
            };
        }
        for s in self.requests.iter_mut() {
            if s.acked.is_none() && s.tries < MAX_TRIES && now_s - s.last_try_s >= RETRY_S {
                s.tries += 1;
                s.last_try_s = now_s;
                if let Some(m) = mapping::set_message_interval(target, s.id, rate_hz) {
                    out.push(m);
                }
            }
        }
    }
}
