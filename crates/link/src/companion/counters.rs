//! The companion's counters for the run summary: what each stage admitted, dropped, sent
//! and said, as plain counts (the stream intervals in µs). Filled by [`super::Companion::counters`]
//! from the ingest, output and reports stages.

/// Counters for the summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counters {
    pub gyro_samples: u64,
    pub before_heartbeat: u64,
    pub duplicates: u64,
    pub out_of_order: u64,
    pub gap_resets: u64,
    pub rejected_values: u64,
    /// Telemetry from another sender than the autopilot once pinned (the sum of the next two).
    pub wrong_target: u64,
    /// ... from another system.
    pub wrong_system: u64,
    /// ... from the autopilot's system but another component.
    pub wrong_component: u64,
    /// Vehicle heartbeats of a sender that is not (cannot become) the autopilot.
    pub foreign_heartbeats: u64,
    /// Candidate autopilots released for want of gyro telemetry within `pin_confirm_s`.
    pub candidates_released: u64,
    /// Gyro samples whose servo outputs were older than `max_sample_age_s` (estimator held).
    pub stale_servo: u64,
    /// Gyro samples whose attitude was older than `max_sample_age_s` (diagnosis held).
    pub stale_attitude: u64,
    pub superseded_source: u64,
    pub setpoints_sent: u64,
    pub status_sent: u64,
    pub statustext_sent: u64,
    pub telemetry_losses: u64,
    pub faults_declared: u64,
    pub interval_acks_accepted: u64,
    pub interval_acks_refused: u64,
    /// Streams granted / given up (refused at every rate down to the floor, or never ACKed).
    pub streams_granted: u64,
    pub streams_given_up: u64,
    /// Granted interval of the fast / slow stream group (µs; 0 = not granted yet).
    pub stream_fast_interval_us: u64,
    pub stream_slow_interval_us: u64,
    /// STATUSTEXTs held back as repeats (counted, summarised once per window).
    pub statustext_suppressed: u64,
    /// Samples judged with a scheduled model whose airframe has specific-force gains but
    /// without the source they were identified on: no accelerometer reading beside the gyro
    /// (the model then gets the steady-flight estimate of the ATTITUDE, or level flight), or,
    /// for a `steady_flight` airframe, no ATTITUDE (level flight: a_y = 0, a_z = −g). Said on
    /// STATUSTEXT the first time and whenever the fallback differs from the one last said.
    pub no_specific_force: u64,
}
