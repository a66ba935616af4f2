//! The periodic side of the composition ([`Companion::on_tick`]): heartbeat, stream
//! requests and their outcome, the channel-map download, telemetry staleness, repeated
//! STATUSTEXT summaries and the FTC_* status reports.
//!
//! Input: the local monotonic time `now_s` (s). Output: messages appended to `out`, in this
//! order: HEARTBEAT, stream requests (and what was said of them), parameter requests,
//! STATUSTEXTs, status reports.

use super::reports;
use super::Companion;
use crate::dialect::MavMessage;

impl Companion {
    /// Periodic work: heartbeat, stream requests, staleness, reports.
    pub fn on_tick(&mut self, now_s: f64, out: &mut Vec<MavMessage>) {
        self.reports.start(now_s);
        self.reports.heartbeat(now_s, out);
        if let Some(o) = self.ingest.request_streams(now_s, out) {
            self.say(now_s, o.severity, o.text, out);
            if !o.detail.is_empty() {
                self.reports.note(now_s, None, o.detail);
            }
        }
        if let Some(outcome) = self.params.tick(now_s, self.ingest.autopilot(), out) {
            self.on_channel_map(now_s, outcome, out);
        }
        if let Some((severity, text)) = self.ingest.check_stale(now_s, self.mode) {
            let sample_t_s = self.ingest.last_sample_us().map(|t| t as f64 * 1e-6);
            self.reports
                .telemetry(now_s, sample_t_s, reports::Telemetry::Lost, severity, text);
        }
        self.reports.flush_repeats(now_s);
        self.reports.drain_into(out);
        if self.reports.status_due(now_s) && self.ingest.last_sample_us().is_some() {
            self.latest.stale = self.ingest.stale();
            self.latest.state = self.supervisor.state();
            self.reports.status(now_s, self.mode, &self.latest, out);
        }
    }
}
