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

use crate::plot::{decimate, write_svg, Panel, Series};
use mavftc_link::companion::OutputMode;
use mavftc_link::config::Config;
use mavftc_link::run::{run_companion, run_sitl, Live, Pace, RunSummary, SitlSummary};
use mavftc_link::sitl_face::{Scenario, SitlOptions};
use mavftc_link::transport::Address;
use mavftc_sitl::{Airframe, Vec3};
use std::path::Path;
use std::sync::atomic::Ordering;
use std::sync::Arc;

/// The shipped default scenario.
pub const DEMO_SCENARIO: &str = include_str!("../../../sitl/scenarios/demo.toml");

pub struct DemoOptions {
    pub duration_s: f64,
    pub speedup: f64,
    pub seed: u64,
    pub port: u16,
    pub out: std::path::PathBuf,
    pub quiet: bool,
}

pub struct Flight {
    pub sitl: SitlSummary,
    pub companion: RunSummary,
    pub trace: Vec<(f64, Vec3, Vec3, u8)>,
}

async fn fly(
    af: &Airframe,
    cfg: &Config,
    scenario: &Scenario,
    o: &DemoOptions,
    mode: OutputMode,
    label: &str,
) -> anyhow::Result<Flight> {
    // Port 0 is not possible for the companion's udpout, so pick a free port first.
    let port = if o.port == 0 {
        free_udp_port()?
    } else {
        o.port
    };
    let sitl_addr: Address = format!("udpin:127.0.0.1:{port}").parse()?;
    let comp_addr: Address = format!("udpout:127.0.0.1:{port}").parse()?;
    let live = Arc::new(Live::default());
    let opts = SitlOptions {
        seed: o.seed,
        scenario: scenario.clone(),
        ..Default::default()
    };
    let (done_tx, done_rx) = tokio::sync::oneshot::channel::<()>();
    let finished = std::sync::atomic::AtomicBool::new(false);
    let sitl_fut = async {
        let r = run_sitl(
            &sitl_addr,
            af.clone(),
            opts,
            Pace::RealTime { speedup: o.speedup },
            Some(o.duration_s),
            Some(live.clone()),
            std::future::pending(),
        )
        .await;
        finished.store(true, Ordering::Relaxed);
        let _ = done_tx.send(());
        r
    };
    let comp_fut = async {
        // Let the SITL bind first.
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
        run_companion(
            &comp_addr,
            af.clone(),
            cfg,
            mode,
            Some(live.clone()),
            async {
                let _ = done_rx.await;
            },
        )
        .await
    };
    let status_fut = async {
        let names = [
            "NOMINAL",
            "SUSPECT",
            "CONFIRMED",
            "COMPENSATING",
            "DEGRADED",
        ];
        while !finished.load(Ordering::Relaxed) {
            tokio::time::sleep(std::time::Duration::from_millis(250)).await;
            if !o.quiet {
                let t = live.sim_us.load(Ordering::Relaxed) as f64 * 1e-6;
                let st = live.state.load(Ordering::Relaxed) as usize;
                let m = if live.sitl_mode.load(Ordering::Relaxed) == 1 {
                    "OFFBOARD"
                } else {
                    "AUTO"
                };
                let f = live.fault_mrad_s2.load(Ordering::Relaxed) as f64 * 1e-3;
                eprint!("\r[{label}] t = {t:6.2} / {:.0} s  SITL {m:8}  companion {:12}  |f̂| = {f:5.2} rad/s²   ", o.duration_s, names.get(st).copied().unwrap_or("?"));
            }
        }
        if !o.quiet {
            eprintln!();
        }
    };
    let (s, c, ()) = tokio::join!(sitl_fut, comp_fut, status_fut);
    let (sitl, ap) = s?;
    Ok(Flight {
        sitl,
        companion: c?,
        trace: ap.trace,
    })
}

fn free_udp_port() -> anyhow::Result<u16> {
    let s = std::net::UdpSocket::bind("127.0.0.1:0")?;
    Ok(s.local_addr()?.port())
}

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

fn fault_name(af: &Airframe, f: &mavftc_sitl::fault::FaultSpec) -> String {
    use mavftc_sitl::fault::Fault;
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

/// Run the demo and write the report and plots into `o.out`.
pub async fn run(
    af: &Airframe,
    cfg: &Config,
    scenario: &Scenario,
    o: &DemoOptions,
) -> anyhow::Result<DemoReport> {
    let t0 = std::time::Instant::now();
    std::fs::create_dir_all(&o.out)?;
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
    // Fault detection from the monitor flight (the vehicle flies the same in both up to the fault).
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
    let mut faults = Vec::new();
    for (i, f) in onsets.iter().enumerate() {
        let next = onsets
            .get(i + 1)
            .map(|g| g.onset_s)
            .unwrap_or(f64::INFINITY);
        let in_window = |e: &&&mavftc_link::companion::Event| {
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
            .map(|el| mavftc_link::companion::describe(af, Some(el), None));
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
        faults.push(FaultReport {
            fault: fault_name(af, f),
            onset_s: f.onset_s,
            detected_s,
            delay_ms: detected_s.map(|t| (t - f.onset_s) * 1e3),
            blamed,
            confirmed_s: conf.and_then(|e| e.sample_t_s),
        });
    }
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
    std::fs::write(
        o.out.join("demo_report.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    let axes = ["p", "q", "r"];
    let panels: Vec<Panel> = (0..3)
        .map(|i| Panel {
            title: format!(
                "Body-rate tracking error {} (vs scripted reference)",
                axes[i]
            ),
            y_label: "rad/s",
            series: vec![
                Series {
                    name: "SITL's own loop",
                    points: decimate(
                        own.trace.iter().map(|r| (r.0, r.1[i] - r.2[i])).collect(),
                        3000,
                    ),
                },
                Series {
                    name: "with companion FTC",
                    points: decimate(
                        ftc.trace.iter().map(|r| (r.0, r.1[i] - r.2[i])).collect(),
                        3000,
                    ),
                },
            ],
        })
        .collect();
    write_svg(&o.out.join("demo_tracking.svg"), "t (s)", &panels)
        .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
    Ok(report)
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
