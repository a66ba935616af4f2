//! One flight of the demo: the SITL and the companion in one process over loopback UDP,
//! paced at `speedup` × real time, with a status line on stderr unless `quiet`.
//!
//! Inputs: airframe, parameters, scenario, [`DemoOptions`], the companion's output mode and a
//! label for the status line. Output: a [`Flight`] (the SITL's and the companion's summaries
//! and the SITL's trace: time s, body rates and reference rad/s, mode).

use super::DemoOptions;
use mavftc_link::companion::OutputMode;
use mavftc_link::config::Config;
use mavftc_link::run::{run_companion, run_sitl, Live, Pace, RunSummary, SitlSummary};
use mavftc_link::sitl_face::{Scenario, SitlOptions};
use mavftc_link::transport::Address;
use mavftc_sitl::{Airframe, Vec3};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// What one flight produced.
pub struct Flight {
    pub sitl: SitlSummary,
    pub companion: RunSummary,
    pub trace: Vec<(f64, Vec3, Vec3, u8)>,
}

/// Print the live status every 250 ms until `finished` (nothing when quiet).
async fn status_line(live: &Live, finished: &AtomicBool, o: &DemoOptions, label: &str) {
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
}

pub(super) async fn fly(
    af: &Airframe,
    cfg: &Config,
    scenario: &Scenario,
    o: &DemoOptions,
    mode: OutputMode,
    label: &str,
) -> Result<Flight, super::DemoError> {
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
        // The plot's trace: 50 Hz over the whole flight.
        trace_rows: (o.duration_s * 50.0).ceil() as usize + 1,
        ..Default::default()
    };
    let (done_tx, done_rx) = tokio::sync::oneshot::channel::<()>();
    let finished = AtomicBool::new(false);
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
    let status_fut = status_line(&live, &finished, o, label);
    let (s, c, ()) = tokio::join!(sitl_fut, comp_fut, status_fut);
    let (sitl, ap) = s?;
    Ok(Flight {
        sitl,
        companion: c?,
        trace: ap.trace,
    })
}

fn free_udp_port() -> Result<u16, super::DemoError> {
    let s = std::net::UdpSocket::bind("127.0.0.1:0").map_err(super::DemoError::Port)?;
    Ok(s.local_addr().map_err(super::DemoError::Port)?.port())
}
