//! Rate limits on repeating STATUSTEXT, so that a flapping link or a repeating notice does
//! not flood the ground station.
//!
//! Inputs: each text the reports stage is asked to send, with its local time `now_s` (s);
//! telemetry losses and recoveries as [`Telemetry`] episodes; the window `window_s` (s,
//! `companion.statustext_window_s`) and the staleness timeout `stale_timeout_s` (s). Outputs:
//! whether to send a text now ([`Verdict`]) and, from [`Repeats::flush`] / [`Episodes::flush`]
//! at the end of a window, one summary text (≤ 50 bytes where the counts allow).
//!
//! Contracts:
//! - telemetry ([`Episodes`]): the first loss and its recovery are said at once and open a
//!   window; further losses and recoveries within it are counted, and at its end summarised
//!   once ("mavftc: telemetry lost 7x in 10 s, longest 0.4 s"), which opens the next window;
//!   a window with nothing held back closes, and the next loss is said at once again. A
//!   loss's length is from its declaration to its recovery plus `stale_timeout_s` (the time
//!   without samples before a loss is declared), in local time;
//! - other texts ([`Repeats`]): a text is keyed by its wording with every number replaced
//!   (so "link back after 1.2 s" and "… 0.4 s" are the same); the first is said at once and
//!   opens that key's window, repeats within it are counted and summarised once at its end
//!   ("mavftc: repeated 5x in 10 s: <text>"); at most [`MAX_KEYS`] keys are followed (a new
//!   key beyond them is said, not followed);
//! - texts of severity ≤ 3 (ERROR and worse: fault declarations) are never held back;
//! - summaries are not themselves limited: at most one per key per window.

/// Most distinct texts followed at once.
pub const MAX_KEYS: usize = 32;

/// Severity at or below which a text is always sent (MAV_SEVERITY_ERROR).
pub const ALWAYS_SAID_SEVERITY: u8 = 3;

/// Whether to send a text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Send,
    /// Held back as a repeat (counted, summarised later).
    Hold,
}

/// A telemetry loss or recovery.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Telemetry {
    Lost,
    Back,
}

/// The telemetry loss/recovery limiter.
#[derive(Debug, Clone)]
pub struct Episodes {
    window_s: f64,
    stale_timeout_s: f64,
    window_start_s: Option<f64>,
    losses: u32,
    held: u32,
    longest_s: f64,
    lost_at_s: Option<f64>,
    say_back: bool,
}

impl Episodes {
    pub fn new(window_s: f64, stale_timeout_s: f64) -> Self {
        Self {
            window_s,
            stale_timeout_s,
            window_start_s: None,
            losses: 0,
            held: 0,
            longest_s: 0.0,
            lost_at_s: None,
            say_back: false,
        }
    }

    /// A loss or recovery at `now_s` (s): send it now or hold it.
    pub fn on(&mut self, now_s: f64, what: Telemetry) -> Verdict {
        match what {
            Telemetry::Lost => {
                self.lost_at_s = Some(now_s);
                self.losses += 1;
                if self.window_start_s.is_none() {
                    self.window_start_s = Some(now_s);
                    self.losses = 1;
                    self.say_back = true;
                    return Verdict::Send;
                }
            }
            Telemetry::Back => {
                let since = self.lost_at_s.take().unwrap_or(now_s);
                self.longest_s = self.longest_s.max(now_s - since + self.stale_timeout_s);
                if self.say_back || self.window_start_s.is_none() {
                    self.say_back = false;
                    return Verdict::Send;
                }
            }
        }
        self.held += 1;
        Verdict::Hold
    }

    /// At `now_s` (s): the summary of a window that ended with texts held back.
    pub fn flush(&mut self, now_s: f64) -> Option<String> {
        let start = self.window_start_s?;
        if now_s - start < self.window_s {
            return None;
        }
        if self.held == 0 {
            self.window_start_s = None;
            self.losses = 0;
            self.longest_s = 0.0;
            return None;
        }
        let text = format!(
            "mavftc: telemetry lost {}x in {} s, longest {:.1} s",
            self.losses,
            secs(now_s - start),
            self.longest_s
        );
        self.window_start_s = Some(now_s);
        self.held = 0;
        self.longest_s = 0.0;
        // A loss still going on belongs to the next window.
        self.losses = u32::from(self.lost_at_s.is_some());
        self.say_back = false;
        Some(text)
    }
}

#[derive(Debug, Clone)]
struct Followed {
    key: String,
    text: String,
    window_start_s: f64,
    held: u32,
}

/// The limiter of other repeating texts.
#[derive(Debug, Clone)]
pub struct Repeats {
    window_s: f64,
    followed: Vec<Followed>,
}

impl Repeats {
    pub fn new(window_s: f64) -> Self {
        Self {
            window_s,
            followed: Vec::with_capacity(MAX_KEYS),
        }
    }

    /// A text of `severity` at `now_s` (s): send it now or hold it.
    pub fn on(&mut self, now_s: f64, severity: u8, text: &str) -> Verdict {
        if severity <= ALWAYS_SAID_SEVERITY {
            return Verdict::Send;
        }
        let key = key_of(text);
        if let Some(f) = self.followed.iter_mut().find(|f| f.key == key) {
            f.held += 1;
            f.text = text.to_string();
            return Verdict::Hold;
        }
        if self.followed.len() < MAX_KEYS {
            self.followed.push(Followed {
                key,
                text: text.to_string(),
                window_start_s: now_s,
                held: 0,
            });
        }
        Verdict::Send
    }

    /// At `now_s` (s): summaries of the windows that ended with texts held back (appended to
    /// `out`); windows that ended without are closed.
    pub fn flush(&mut self, now_s: f64, out: &mut Vec<String>) {
        let w = self.window_s;
        self.followed.retain_mut(|f| {
            if now_s - f.window_start_s < w {
                return true;
            }
            if f.held == 0 {
                return false;
            }
            let text = format!(
                "mavftc: repeated {}x in {} s: {}",
                f.held,
                secs(now_s - f.window_start_s),
                f.text.strip_prefix("mavftc: ").unwrap_or(&f.text)
            );
            out.push(text);
            f.held = 0;
            f.window_start_s = now_s;
            true
        });
    }
}

/// Whole seconds for a text.
fn secs(s: f64) -> String {
    format!("{:.0}", s.max(0.0))
}

/// The text with every number (digits, with their decimal points) replaced by `#`.
pub fn key_of(text: &str) -> String {
    let mut key = String::with_capacity(text.len());
    let mut in_number = false;
    for c in text.chars() {
        if c.is_ascii_digit() || (in_number && c == '.') {
            if !in_number {
                key.push('#');
            }
            in_number = true;
        } else {
            in_number = false;
            key.push(c);
        }
    }
    key
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_do_not_make_a_text_new() {
        assert_eq!(
            key_of("mavftc: link back after 1.2 s (3 tries)"),
            key_of("mavftc: link back after 10.45 s (12 tries)")
        );
        assert_ne!(
            key_of("FTC Nominal->Suspect: a"),
            key_of("FTC Suspect->Nominal: a")
        );
    }

    #[test]
    fn a_flapping_link_is_said_once_then_summarised_per_window() {
        let mut e = Episodes::new(10.0, 0.2);
        let mut sent = 0;
        let mut summaries = Vec::new();
        // Lost every 0.5 s for 0.1 s, for 60 s.
        for k in 0..120 {
            let t = k as f64 * 0.5;
            for (dt, what) in [(0.0, Telemetry::Lost), (0.1, Telemetry::Back)] {
                if e.on(t + dt, what) == Verdict::Send {
                    sent += 1;
                }
            }
            if let Some(s) = e.flush(t + 0.2) {
                summaries.push(s);
            }
        }
        assert_eq!(sent, 2, "the first loss and its recovery");
        assert_eq!(summaries.len(), 5, "{summaries:?}");
        assert_eq!(
            summaries[0],
            "mavftc: telemetry lost 21x in 10 s, longest 0.3 s"
        );
        assert!(summaries.iter().all(|s| s.len() <= 50), "{summaries:?}");
        // Quiet for a window: closed; the next loss is said at once.
        assert!(e.flush(80.0).is_some(), "the last window's summary");
        assert_eq!(e.flush(100.0), None, "a quiet window closes");
        assert_eq!(e.on(200.0, Telemetry::Lost), Verdict::Send);
        assert_eq!(e.on(200.5, Telemetry::Back), Verdict::Send);
    }

    #[test]
    fn a_recovery_after_a_window_closed_is_said() {
        let mut e = Episodes::new(10.0, 0.2);
        assert_eq!(e.on(0.0, Telemetry::Lost), Verdict::Send);
        assert_eq!(e.on(1.0, Telemetry::Back), Verdict::Send);
        assert_eq!(e.on(2.0, Telemetry::Lost), Verdict::Hold);
        let s = e.flush(10.0).unwrap();
        assert_eq!(s, "mavftc: telemetry lost 2x in 10 s, longest 1.2 s");
        // Still lost: the next window holds its recovery and summarises it.
        assert_eq!(e.on(15.0, Telemetry::Back), Verdict::Hold);
        let s = e.flush(20.0).unwrap();
        assert_eq!(s, "mavftc: telemetry lost 1x in 10 s, longest 13.2 s");
        assert_eq!(e.flush(30.0), None);
        assert_eq!(e.on(31.0, Telemetry::Lost), Verdict::Send);
    }

    #[test]
    fn repeats_are_held_and_summarised_but_errors_never() {
        let mut r = Repeats::new(10.0);
        let mut out = Vec::new();
        assert_eq!(r.on(0.0, 5, "mavftc: link back after 1.0 s"), Verdict::Send);
        for k in 1..=5 {
            assert_eq!(
                r.on(k as f64, 5, "mavftc: link back after 2.5 s"),
                Verdict::Hold
            );
            assert_eq!(r.on(k as f64, 2, "FTC fault"), Verdict::Send);
        }
        r.flush(9.0, &mut out);
        assert!(out.is_empty());
        r.flush(10.0, &mut out);
        assert_eq!(out, ["mavftc: repeated 5x in 10 s: link back after 2.5 s"]);
        r.flush(20.0, &mut out);
        assert_eq!(out.len(), 1, "a quiet window closes");
        assert_eq!(
            r.on(21.0, 5, "mavftc: link back after 1.0 s"),
            Verdict::Send
        );
    }
}
