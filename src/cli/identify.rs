//! `mavftc identify LOG.tlog [LOG2 …] --airframe TEMPLATE.toml --out AIRFRAME.toml [--json]
//! [--segment t0:t1] [--set identify.KEY=VALUE]…`: the normalised angular-acceleration model
//! from a nominal flight log.
//!
//! Input: a MAVLink tlog (8-byte big-endian µs receive time + one frame, as MAVProxy and
//! pymavlink write it), a PX4 ULog (`.ulg`, told by its magic bytes whatever its name, read
//! as the MAVLink PX4 would have sent: [`mavftc::link::ulog`]) or an ArduPilot DataFlash log
//! (`.BIN`, told by its leading FMT message A3 95 80, read as the MAVLink ArduPilot would
//! have sent: [`mavftc::link::dataflash`]), a template airframe in the normalised form. Output: the identified
//! airframe TOML (uncertainty included), the per-axis fit table on stdout (or the whole
//! result as JSON with `--json`). `--segment` limits the fit to t0..t1 s of the vehicle's boot
//! clock (one log only). Several logs of one vehicle are fitted together (`identify::fit_flights`:
//! each log its own clock, window and held-out split, the rows stacked), e.g. a calm flight and
//! a turbulent one. A log without enough excitation is refused with the message naming axis and manoeuvre.

use anyhow::{bail, Context, Result};
use mavftc::airframe::SpecificForceSource;
use mavftc::identify::{self, IdentifyParams, Options, Template};
use mavftc::link::identify_input::series_from_messages;
use mavftc::link::tlog::{TlogMessage, TlogReader};
use mavftc::link::{dataflash, ulog};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct IdentifyArgs {
    /// Log(s) of nominal flights of one vehicle: MAVLink telemetry (.tlog), PX4 ULog (.ulg,
    /// told by its magic bytes) or ArduPilot DataFlash (.BIN, told by its leading FMT
    /// message). Several logs are fitted together as one regression.
    #[arg(required = true, num_args = 1..)]
    pub log: Vec<PathBuf>,
    /// Template airframe (normalised form): servo map, fallback values.
    #[arg(long)]
    pub airframe: PathBuf,
    /// Where to write the identified airframe.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the result as JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Only t0:t1 (s, vehicle boot clock); one log only.
    #[arg(long)]
    pub segment: Option<String>,
    /// Also report the identified model's residual RMS on this other log (tlog, ULog or
    /// DataFlash; no refit).
    #[arg(long)]
    pub check: Option<PathBuf>,
    /// Override an `[identify]` parameter, e.g. `--set identify.holdout_every=4`.
    #[arg(long = "set")]
    pub set: Vec<String>,
}

/// The messages of a log with their times (µs): an ArduPilot DataFlash log (starts with a
/// FMT message) through `link::dataflash`, a PX4 ULog (starts with the ULog magic) through
/// `link::ulog` (both synthesised MAVLink, times on the autopilot's boot clock; the
/// reader's accounting line on stderr), else a tlog through the shared reader (`link::tlog`: it
/// resynchronises past bad records and counts what it skipped).
fn read_log(path: &std::path::Path) -> Result<Vec<TlogMessage>> {
    if dataflash::is_dataflash_file(path) {
        let (msgs, stats) =
            dataflash::read_file(path).with_context(|| format!("{}", path.display()))?;
        eprintln!("{}: {}", path.display(), stats.line());
        return Ok(msgs);
    }
    if ulog::is_ulog_file(path) {
        let (msgs, stats) = ulog::read_file(path).with_context(|| format!("{}", path.display()))?;
        eprintln!("{}: {}", path.display(), stats.line());
        return Ok(msgs);
    }
    let reader = TlogReader::open(path).with_context(|| format!("{}", path.display()))?;
    Ok(reader.collect())
}

fn options(a: &IdentifyArgs) -> Result<Options> {
    let mut text = String::new();
    for s in &a.set {
        let (k, v) = s
            .split_once('=')
            .context("--set wants identify.KEY=VALUE")?;
        let k = k
            .strip_prefix("identify.")
            .context("--set: only identify.* keys here")?;
        text.push_str(&format!("{k} = {v}\n"));
    }
    let params: IdentifyParams = if text.is_empty() {
        IdentifyParams::default()
    } else {
        let mut t: toml::Table = toml::to_string(&IdentifyParams::default())?.parse()?;
        t.extend(text.parse::<toml::Table>().context("--set value")?);
        t.try_into().context("--set")?
    };
    params.validate()?;
    let segment_s = match &a.segment {
        None => None,
        Some(s) => {
            let (t0, t1) = s.split_once(':').context("--segment wants t0:t1")?;
            Some((t0.parse()?, t1.parse()?))
        }
    };
    Ok(Options { params, segment_s })
}

pub(super) fn run(a: IdentifyArgs) -> Result<()> {
    let text = std::fs::read_to_string(&a.airframe)
        .with_context(|| format!("{}", a.airframe.display()))?;
    let mut tpl =
        Template::from_toml_str(&text).with_context(|| format!("{}", a.airframe.display()))?;
    let opts = options(&a)?;
    if opts.params.steady_specific_force {
        tpl.normalised.specific_force_source = SpecificForceSource::SteadyFlight;
    }
    if a.log.len() > 1 && opts.segment_s.is_some() {
        bail!("--segment applies to one log; give one log or no segment");
    }
    let mut flights = Vec::with_capacity(a.log.len());
    for log in &a.log {
        let msgs = read_log(log)?;
        if msgs.is_empty() {
            bail!("{}: no MAVLink frame found", log.display());
        }
        let msgs_len = msgs.len();
        let series =
            series_from_messages(msgs.into_iter().map(|m| (m.time_us, m.header, m.msg)), &tpl)
                .with_context(|| format!("{}", log.display()))?;
        let valid = series.valid.iter().filter(|v| **v).count();
        let vmax = series.airspeed_m_s.iter().copied().fold(0.0, f64::max);
        eprintln!(
            "{}: {} frames, {} gyro samples ({valid} valid: armed, servo and airspeed present), max airspeed {vmax:.1} m/s",
            log.display(),
            msgs_len,
            series.len()
        );
        flights.push(series);
    }
    let id = identify::fit_flights(&flights, &tpl, &opts)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&id)?);
    } else {
        print!("{}", id.table());
    }
    if let Some(other) = &a.check {
        let msgs = read_log(other)?;
        let s2 = series_from_messages(
            msgs.into_iter().map(|m| (m.time_us, m.header, m.msg)),
            &id.airframe,
        )?;
        let r = identify::residual_rms(&s2, &id.airframe, &opts)?;
        println!(
            "cross-flight check on {}: residual RMS roll {:.4}, pitch {:.4}, yaw {:.4} rad/s^2 (all in-flight samples)",
            other.display(),
            r[0],
            r[1],
            r[2]
        );
    }
    if let Some(out) = &a.out {
        let cmd: Vec<String> = std::env::args().collect();
        let body = format!("# command: {}\n{}", cmd.join(" "), id.to_airframe_toml());
        std::fs::write(out, body).with_context(|| format!("{}", out.display()))?;
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}
