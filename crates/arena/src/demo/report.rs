//! The demo's report: for each injected fault, when the companion (monitor flight) first
//! declared a fault or left NOMINAL after the onset, when it confirmed, and what it blamed;
//! the false alarms before the first fault; the tracking RMSE of both flights.
//!
//! Inputs: the airframe, the scenario and the monitor flight's companion summary. Times are
//! the autopilot's sample times (s); delays in ms. A fault's window runs from its onset to
//! the next fault's onset.

use super::flight::Flight;
use mavftc_link::companion::{describe, Event};
use mavftc_link::sitl_face::Scenario;
use mavftc_sitl::fault::{Fault, FaultSpec};
use mavftc_sitl::Airframe;

/// One row of the report: an injected fault and what the companion made of it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FaultReport {
    pub fault: String,
    pub onset_s: f64,
    pub detected_s: Option<f64>,
    pub delay_ms: Option<f64>,
    pub blamed: Option<String>,
    pub confirmed_s: Option<f64>,
}

/// The demo's report.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DemoReport {
    pub faults: Vec<FaultReport>,
    pub track_rmse_own_rad_s: [f64; 3],
    pub track_rmse_companion_rad_s: [f64; 3],
    pub rmse_ratio: [f64; 3],
    pub false_alarms_before_first_fault: usize,
    pub wall_time_s: f64,
}

fn fault_name(af: &Airframe, f: &FaultSpec) -> String {
    match f.fault {
        Fault::Surface { index, fault } => format!(
            "{fault:?} on {}",
            af.surfaces
                .get(index)
                .map(|s| s.name.as_str())
                .unwrap_or("?")
        ),
        Fault::Gyro { axis, fault } => {
            format!("{fault:?} on gyro {}", ["p", "q", "r"][axis.min(2)])
        }
        Fault::Additive { fault } => format!("additive {fault:?}"),
    }
}

/// The report row of fault `f`, whose window ends at `next` (s), from the transition events
/// `events` and the monitor flight `own`.
fn fault_report(
    af: &Airframe,
    own: &Flight,
    events: &[&Event],
    f: &FaultSpec,
    next: f64,
) -> FaultReport {
    let in_window = |e: &&&Event| {
        e.sample_t_s
            .map(|t| t >= f.onset_s && t < next)
            .unwrap_or(false)
    };
    let det = events
        .iter()
        .filter(in_window)
        .find(|e| e.state.map(|s| s as u8 >= 1).unwrap_or(false));
    let conf = events
        .iter()
        .filter(in_window)
        .find(|e| e.state.map(|s| s as u8 >= 2).unwrap_or(false));
    // The settled blame: the last element the diagnoser named within the fault's window.
    let blamed = own
        .companion
        .events
        .iter()
        .filter(|e| {
            e.state.is_none()
                && e.sample_t_s
                    .map(|t| t >= f.onset_s && t < next)
                    .unwrap_or(false)
        })
        .filter_map(|e| e.element)
        .last()
        .map(|el| describe(af, Some(el), None));
    // Detected: the companion's first fault declaration in the window (which includes a
    // fault of another unit declared while the first is still being handled), else the
    // supervisor's first move away from NOMINAL.
    let declared = own
        .companion
        .detections
        .iter()
        .find(|d| d.sample_t_s >= f.onset_s && d.sample_t_s < next)
        .map(|d| d.sample_t_s);
    let detected_s = declared.or(det.and_then(|e| e.sample_t_s));
    FaultReport {
        fault: fault_name(af, f),
        onset_s: f.onset_s,
        detected_s,
        delay_ms: detected_s.map(|t| (t - f.onset_s) * 1e3),
        blamed,
        confirmed_s: conf.and_then(|e| e.sample_t_s),
    }
}

/// The report rows of every fault of `scenario` (by onset) and the false alarms before the
/// first, from the monitor flight `own` (the vehicle flies the same in both flights up to the
/// fault).
pub(super) fn fault_reports(
    af: &Airframe,
    scenario: &Scenario,
    own: &Flight,
) -> (Vec<FaultReport>, usize) {
    let mut onsets: Vec<_> = scenario.faults.iter().collect();
    onsets.sort_by(|a, b| a.onset_s.total_cmp(&b.onset_s));
    let events: Vec<_> = own
        .companion
        .events
        .iter()
        .filter(|e| e.state.is_some())
        .collect();
    let first_onset = onsets.first().map(|f| f.onset_s).unwrap_or(f64::INFINITY);
    let false_alarms = events
        .iter()
        .filter(|e| {
            e.sample_t_s.unwrap_or(0.0) < first_onset
                && e.state.map(|s| s as u8 >= 1).unwrap_or(false)
        })
        .count();
    let faults = onsets
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let next = onsets
                .get(i + 1)
                .map(|g| g.onset_s)
                .unwrap_or(f64::INFINITY);
            fault_report(af, own, &events, f, next)
        })
        .collect();
    (faults, false_alarms)
}
