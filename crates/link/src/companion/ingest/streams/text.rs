//! The words of the stream requests: message names, ArduPilot's "too fast" STATUSTEXT, and
//! the one [`Outcome`] said when every request is settled.
//!
//! Inputs: the settled requests and the rates asked (Hz). Outputs: texts (a STATUSTEXT of at
//! most 50 bytes, a longer event line). Contract: the STATUSTEXT names the fast group's
//! granted rate and the rate refused, and how many streams were given up; the event line
//! names each and why.

use super::{GaveUp, Rates, Request, State, FAST, SLOW};

/// A stream's name for the outcome text.
pub fn name(id: u32) -> &'static str {
    const NAMES: [&str; 12] = [
        "HIGHRES_IMU",
        "ATTITUDE",
        "SERVO_OUTPUT_RAW",
        "ATTITUDE_TARGET",
        "VFR_HUD",
        "PID_TUNING",
        "CURRENT_MODE",
        "EKF_STATUS_REPORT",
        "EXTENDED_SYS_STATE",
        "NAV_CONTROLLER_OUTPUT",
        "SCALED_PRESSURE",
        "GLOBAL_POSITION_INT",
    ];
    FAST.iter()
        .chain(SLOW.iter())
        .position(|&k| k == id)
        .map_or("?", |i| NAMES[i])
}

/// What to say once every request is settled.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// MAV_SEVERITY: 4 (warning) if the fast rate was refused or a fast stream is missing,
    /// else 6 (info).
    pub severity: u8,
    /// Short enough for one STATUSTEXT (50 bytes), e.g. `mavftc: streams 40 Hz (250 refused)`.
    pub text: String,
    /// Every stream given up and why (empty if none), for the event log.
    pub detail: String,
}

/// `N` of ArduPilot's "Requested rate for message ID N too fast. Increase SCHED_LOOP_RATE".
pub fn too_fast_id(text: &str) -> Option<u32> {
    let rest = text.strip_prefix("Requested rate for message ID ")?;
    let end = rest.find(|c: char| !c.is_ascii_digit())?;
    rest[end..].starts_with(" too fast").then_some(())?;
    rest[..end].parse().ok()
}

/// A rate for a text: at most two decimals, no trailing zeros (40, 31.25, 41.67).
pub fn hz_text(hz: f64) -> String {
    let s = format!("{:.2}", hz);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

pub(super) fn outcome_of(requests: &[Request], rates: &Rates) -> Outcome {
    let lead = requests
        .iter()
        .find(|r| !r.slow && matches!(r.state, State::Granted { .. }));
    let asked = hz_text(rates.fast_hz);
    let mut severity = 6;
    let mut text = match lead.map(|r| (r.state, r.refused_us.is_some())) {
        Some((State::Granted { interval_us }, refused)) => {
            let got = hz_text(1e6 / interval_us as f64);
            if refused {
                severity = 4;
                format!("mavftc: streams {got} Hz ({asked} refused)")
            } else {
                format!("mavftc: streams {got} Hz")
            }
        }
        _ => {
            severity = 4;
            format!("mavftc: no stream granted ({asked} Hz asked)")
        }
    };
    let lost: Vec<&Request> = requests
        .iter()
        .filter(|r| matches!(r.state, State::GaveUp(_)))
        .collect();
    if !lost.is_empty() {
        text.push_str(&format!(", {} not granted", lost.len()));
        if lost.iter().any(|r| !r.slow && FAST[..3].contains(&r.id)) {
            severity = 4;
        }
    }
    let detail = lost
        .iter()
        .map(|r| match r.state {
            State::GaveUp(GaveUp::NoAck) => format!("{} (no ACK)", name(r.id)),
            _ => format!("{} (refused)", name(r.id)),
        })
        .collect::<Vec<_>>()
        .join(", ");
    let detail = if detail.is_empty() {
        detail
    } else {
        format!("mavftc: streams not granted: {detail}")
    };
    Outcome {
        severity,
        text,
        detail,
    }
}
