//! `mavftc reproduce`: the arguments, their validation, the outputs (signals.csv, fig2..fig4
//! SVG, summary.json in `--out`) and the text summary (or one JSON object with `--json`).

use super::Common;
use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use mavftc::reproduce::cao2019;
use mavftc::sitl::actuator::ActuatorModel;
use mavftc::sitl::Airframe;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Paper {
    /// Cao, Tang & Zhang 2019 (seed 000) §5.
    Cao2019,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limits {
    /// No actuator limits (the paper).
    Ideal,
    /// The airframe file's position/rate limits and lag.
    Real,
}

#[derive(clap::Args, Debug)]
pub struct ReproduceArgs {
    pub paper: Paper,
    /// Output folder for CSV, plots and summary.
    #[arg(long, default_value = "out/cao2019")]
    pub out: PathBuf,
    /// Print exactly one JSON object on stdout (files are still written).
    #[arg(long)]
    pub json: bool,
    #[arg(long, value_enum, default_value = "ideal")]
    pub limits: Limits,
    /// Seed of the disturbance.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Simulated duration (s).
    #[arg(long, default_value_t = 20.0)]
    pub duration: f64,
    /// Integration and control step (s).
    #[arg(long, default_value_t = 1e-3)]
    pub dt: f64,
    #[command(flatten)]
    pub common: Common,
}

pub(super) fn reproduce(a: ReproduceArgs) -> Result<()> {
    if !(a.duration.is_finite() && a.duration > METRIC_MIN_DURATION_S && a.duration <= 3600.0) {
        bail!(
            "--duration must be in ({METRIC_MIN_DURATION_S}, 3600] s, got {}",
            a.duration
        );
    }
    if !(a.dt.is_finite() && a.dt >= 1e-5 && a.dt <= 0.02) {
        bail!("--dt must be in [1e-5, 0.02] s, got {}", a.dt);
    }
    let (af, config) = a.common.load()?;
    let opts = cao2019::Options {
        actuators: match a.limits {
            Limits::Ideal => ActuatorModel::Ideal,
            Limits::Real => ActuatorModel::Real,
        },
        seed: a.seed,
        duration_s: a.duration,
        dt_s: a.dt,
        config,
        ..Default::default()
    };
    let t0 = Instant::now();
    let mut outcome = cao2019::run(&af, &opts)?;
    outcome.summary.wall_time_s = t0.elapsed().as_secs_f64();
    write_outputs(&a.out, &af, &outcome)?;
    let s = &outcome.summary;
    if a.json {
        println!("{}", serde_json::to_string(s)?);
    } else {
        print_summary(s, &a.out);
    }
    Ok(())
}

const METRIC_MIN_DURATION_S: f64 = cao2019::METRIC_START_S;

fn write_outputs(dir: &Path, af: &Airframe, o: &cao2019::Outcome) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let csv = dir.join("signals.csv");
    std::fs::write(&csv, cao2019::csv(af, &o.ftc, &o.contrast))
        .with_context(|| format!("writing {}", csv.display()))?;
    cao2019::plots(af, dir, &o.ftc, &o.contrast)
        .map_err(|e| anyhow::anyhow!("plotting into {}: {e}", dir.display()))?;
    let sum = dir.join("summary.json");
    std::fs::write(&sum, serde_json::to_string_pretty(&o.summary)?)
        .with_context(|| format!("writing {}", sum.display()))?;
    Ok(())
}

fn print_summary(s: &cao2019::Summary, dir: &Path) {
    let f = |v: &[f64; 3]| format!("[{:.4}, {:.4}, {:.4}]", v[0], v[1], v[2]);
    println!(
        "cao2019 reproduction, limits {}, seed {}, {} s at dt {} s",
        s.limits, s.seed, s.duration_s, s.dt_s
    );
    for (name, g, fig) in [
        ("configured", s.gamma, &s.figures),
        ("paper", s.paper_params.gamma, &s.paper_params.figures),
    ] {
        println!("  observer {name} (gamma = {g}):");
        println!(
            "    fault RMSE (rad/s², p q r, t ≥ 2 s)      {}",
            f(&fig.fault_rmse)
        );
        println!(
            "    rate tracking RMSE FTC (rad/s)          {}",
            f(&fig.track_rmse_ftc)
        );
        println!(
            "    rate tracking RMSE contrast (rad/s)     {}",
            f(&fig.track_rmse_contrast)
        );
        println!(
            "    contrast / FTC                          {}",
            f(&fig.track_rmse_ratio)
        );
        println!(
            "    attitude RMSE FTC / contrast (rad)      {} / {}",
            f(&fig.attitude_rmse_ftc),
            f(&fig.attitude_rmse_contrast)
        );
        println!(
            "    saturated fraction FTC / contrast       {:.4} / {:.4}",
            fig.saturated_fraction, fig.saturated_fraction_contrast
        );
    }
    println!(
        "  wrote {}/signals.csv, fig2..fig4 SVG, summary.json ({:.2} s wall)",
        dir.display(),
        s.wall_time_s
    );
}
