//! The non-gyro side of the composition: a decoded message other than a gyro sample routed
//! to the stage that takes it (parameter values to the channel-map download, everything else
//! to [`super::ingest`]), a link event to the reports, and the STATUSTEXT helper every path
//! shares.
//!
//! Inputs: a message with its sender (system, component) and local arrival time `now_s` (s),
//! or a [`LinkEvent`]. Outputs: messages appended to `out`, in the order the stages produce
//! them; a gyro sample admitted by ingest continues in [`super::gyro_path`].

use super::ingest::Observed;
use super::params::{self, MapOutcome};
use super::Companion;
use crate::dialect::MavMessage;
use crate::mapping::Inbound;
use crate::transport::LinkEvent;

impl Companion {
    /// Handle one message from system `sys`, component `comp`.
    pub fn on_message(
        &mut self,
        now_s: f64,
        sys: u8,
        comp: u8,
        msg: &Inbound,
        out: &mut Vec<MavMessage>,
    ) {
        self.reports.start(now_s);
        if let Inbound::ParamValue {
            name,
            value,
            param_type,
            ..
        } = msg
        {
            // From the autopilot being asked, or — before the first request — from the
            // pinned one (kept for that request; see `ParamsStage::on_value`).
            let pinned = self.ingest.autopilot().map(|(s, c, _)| (s, c));
            let from = Some((sys, comp));
            if self.params.asking() == from || (self.params.idle() && pinned == from) {
                self.params.on_value(name, *value, *param_type);
            }
        }
        match self.ingest.observe(now_s, sys, comp, msg) {
            Observed::Nothing => {}
            Observed::Notice(severity, text) => self.say(now_s, severity, text, out),
            Observed::Gyro(g) => self.on_gyro(now_s, &g, out),
        }
    }

    /// A change of the link's connection, from the transport: a loss goes to the event log
    /// (nothing can be said on a lost link); a recovery is said by STATUSTEXT, which goes out
    /// on the restored link. Telemetry staleness is still judged by `on_tick`.
    pub fn on_link_event(&mut self, now_s: f64, event: &LinkEvent, out: &mut Vec<MavMessage>) {
        self.reports.start(now_s);
        let sample_t_s = self.ingest.last_sample_us().map(|t| t as f64 * 1e-6);
        match event {
            LinkEvent::Lost { reason } => {
                let text = format!("mavftc: link lost ({reason})");
                self.reports.note(now_s, sample_t_s, text);
            }
            LinkEvent::Restored { down_s, attempts } => {
                let text = format!("mavftc: link back after {down_s:.1} s ({attempts} tries)");
                self.say(now_s, 5, text, out);
            }
        }
    }

    /// A STATUSTEXT and an event, stamped with the last admitted sample's time.
    pub(super) fn say(
        &mut self,
        now_s: f64,
        severity: u8,
        text: String,
        out: &mut Vec<MavMessage>,
    ) {
        let sample_t_s = self.ingest.last_sample_us().map(|t| t as f64 * 1e-6);
        self.reports.text(now_s, sample_t_s, severity, text);
        self.reports.drain_into(out);
    }

    /// The channel map settled: use it, report it (log, stderr, STATUSTEXT pieces).
    pub(super) fn on_channel_map(
        &mut self,
        now_s: f64,
        outcome: MapOutcome,
        out: &mut Vec<MavMessage>,
    ) {
        if let MapOutcome::FromAutopilot(m) | MapOutcome::Fallback(m) = &outcome {
            self.ingest.set_servo_calibrations(&m.calibrations());
            tracing::info!("channel map:\n{}", m.report().trim_end());
        }
        let (severity, text) = params::describe(&outcome);
        for piece in params::chunks(&text) {
            self.say(now_s, severity, piece, out);
        }
    }
}
