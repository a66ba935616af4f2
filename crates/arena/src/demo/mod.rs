//! `mavftc demo`: the SITL and the companion in one process, over real loopback UDP.
//!
//! Two flights of the same scenario and seed, each paced at `speedup` × real time:
//! 1. the companion in `monitor` mode (the SITL's own PI rate loop flies);
//! 2. the companion in `rates` mode: it streams corrected rate setpoints, asks the SITL for
//!    OFFBOARD after 0.5 s, and the SITL's inner loop tracks them.
//!
//! The reference in both is seed 000 §5's attitude profile (scaled), timed from the
//! SITL's boot. The report lists each injected fault, when the companion's supervisor
//! left NOMINAL after it (sample time of the autopilot), what it blamed, and the body-rate
//! tracking RMSE of both flights; an SVG of the tracking errors is written beside it.

mod flight;
mod report;

pub use flight::Flight;
pub use report::{DemoReport, FaultReport};

use crate::plot::{per_axis, series, write_svg, Panel};
use flight::fly;
use mavftc_link::companion::OutputMode;
use mavftc_link::config::Config;
use mavftc_link::sitl_face::Scenario;
use mavftc_sitl::{Airframe, Vec3};
use report::fault_reports;
use std::path::Path;

/// The shipped default scenario.
pub const DEMO_SCENARIO: &str = include_str!("../../../../sitl/scenarios/demo.toml");

/// How the demo flies and where it writes.
pub struct DemoOptions {
    /// Simulated seconds per flight.
    pub duration_s: f64,
    /// Pace of each flight (× real time).
    pub speedup: f64,
    /// Seed of the SITL's disturbance and noise.
    pub seed: u64,
    /// Loopback UDP port (0: pick a free one).
    pub port: u16,
    /// Output folder (`demo_report.json`, `demo_tracking.svg`).
    pub out: std::path::PathBuf,
    /// No status line on stderr.
    pub quiet: bool,
}

/// Why the demo stopped.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    #[error("{0}: {1}")]
    Io(std::path::PathBuf, std::io::Error),
    #[error("free UDP port: {0}")]
    Port(std::io::Error),
    #[error(transparent)]
    Address(#[from] mavftc_link::transport::AddressError),
    #[error(transparent)]
    Run(#[from] mavftc_link::run::RunError),
    #[error("report: {0}")]
    Json(#[from] serde_json::Error),
    #[error("plot: {0}")]
    Plot(crate::plot::PlotError),
}

/// Run the demo and write the report and plots into `o.out`.
pub async fn run(
    af: &Airframe,
    cfg: &Config,
    scenario: &Scenario,
    o: &DemoOptions,
) -> Result<DemoReport, DemoError> {
    let t0 = std::time::Instant::now();
    std::fs::create_dir_all(&o.out).map_err(|e| DemoError::Io(o.out.clone(), e))?;
    let own = fly(
        af,
        cfg,
        scenario,
        o,
        OutputMode::Monitor,
        "1/2 monitor (SITL's own loop)",
    )
    .await?;
    let mut cfg_rates = cfg.clone();
    cfg_rates.companion.engage = true;
    cfg_rates.companion.reference_from_boot = true;
    cfg_rates.companion.reference = mavftc_link::config::ReferenceSource::Script;
    cfg_rates.companion.reference_scale = scenario.reference_scale;
    let ftc = fly(
        af,
        &cfg_rates,
        scenario,
        o,
        OutputMode::Rates,
        "2/2 rates (companion FTC)",
    )
    .await?;
    let (faults, false_alarms) = fault_reports(af, scenario, &own);
    let a = own.sitl.track_rmse_rad_s;
    let b = ftc.sitl.track_rmse_rad_s;
    let report = DemoReport {
        faults,
        track_rmse_own_rad_s: a,
        track_rmse_companion_rad_s: b,
        rmse_ratio: [a[0] / b[0], a[1] / b[1], a[2] / b[2]],
        false_alarms_before_first_fault: false_alarms,
        wall_time_s: t0.elapsed().as_secs_f64(),
    };
    let json = o.out.join("demo_report.json");
    std::fs::write(&json, serde_json::to_string_pretty(&report)?)
        .map_err(|e| DemoError::Io(json, e))?;
    tracking_plot(&o.out, &own, &ftc)?;
    Ok(report)
}

/// `demo_tracking.svg`: the body-rate tracking error per axis (rad/s) of both flights.
fn tracking_plot(out: &Path, own: &Flight, ftc: &Flight) -> Result<(), DemoError> {
    let err = |i: usize| move |r: &(f64, Vec3, Vec3, u8)| (r.0, r.1[i] - r.2[i]);
    let panels = per_axis(|i| {
        Panel::new(
            format!(
                "Body-rate tracking error {} (vs scripted reference)",
                ["p", "q", "r"][i]
            ),
            "rad/s",
            vec![
                series("SITL's own loop", &own.trace, 3000, err(i)),
                series("with companion FTC", &ftc.trace, 3000, err(i)),
            ],
        )
    });
    write_svg(&out.join("demo_tracking.svg"), "t (s)", &panels).map_err(DemoError::Plot)
}

/// Print the report.
pub fn print(r: &DemoReport, out: &Path) {
    println!("mavftc demo report");
    println!(
        "  {:<38} {:>8} {:>10} {:>9}  blamed",
        "injected fault", "onset s", "detected s", "delay ms"
    );
    for f in &r.faults {
        println!(
            "  {:<38} {:>8.2} {:>10} {:>9}  {}",
            f.fault,
            f.onset_s,
            f.detected_s
                .map(|t| format!("{t:.3}"))
                .unwrap_or_else(|| "missed".into()),
            f.delay_ms
                .map(|d| format!("{d:.0}"))
                .unwrap_or_else(|| "-".into()),
            f.blamed.as_deref().unwrap_or("-")
        );
    }
    println!(
        "  false alarms before the first fault: {}",
        r.false_alarms_before_first_fault
    );
    let v = |x: &[f64; 3]| format!("[{:.4}, {:.4}, {:.4}]", x[0], x[1], x[2]);
    println!(
        "  rate tracking RMSE, SITL's own loop (rad/s, p q r, t ≥ 2 s): {}",
        v(&r.track_rmse_own_rad_s)
    );
    println!(
        "  rate tracking RMSE, with companion FTC (rad/s):              {}",
        v(&r.track_rmse_companion_rad_s)
    );
    println!(
        "  own / companion:                                            {}",
        v(&r.rmse_ratio)
    );
    println!(
        "  wrote {}/demo_report.json and demo_tracking.svg ({:.1} s wall)",
        out.display(),
        r.wall_time_s
    );
}
