//! `furrow emulate`: the simulated robot behind pseudo-terminals (issue 4).
//!
//! Runs the scenario's plant in real time behind two pseudo-terminals — an RTK receiver
//! sending NMEA and an ODrive answering its ASCII protocol — and prints their paths:
//!
//! ```text
//! gps DIR/gps
//! motor DIR/motor
//! ```
//!
//! (stable symlinks to `/dev/pts/N`; the motor link is replaced when an unplug fault ends).
//! Runs until SIGINT/SIGTERM or `--duration`, then prints what it did on stderr and, with
//! `--truth`, writes the plant's true position at every GPS epoch as CSV. See
//! `furrow_hw_io::emulator` for the models.

use anyhow::{bail, Context, Result};
use furrow_hw_io::emulator::{self, EmulatorConfig, Summary};
use furrow_hw_io::nmea::FixQuality;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `furrow emulate`.
#[derive(clap::Args)]
pub struct EmulateArgs {
    /// The scenario (TOML): robot, plant, `[gps]`, `[encoders]`, `[start]`, `sim.seed`.
    pub config: PathBuf,
    /// Directory of the device symlinks `gps` and `motor` (default: a new one under the
    /// system's temporary directory).
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// Stop after this many seconds (default: run until SIGINT or SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Override a config field (`--set gps.noise_sigma_m=0.05`), as in `furrow sim`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Plant steps per second.
    #[arg(long, default_value_t = 100.0)]
    pub step_hz: f64,
    /// Fix quality at the start: fixed, float, dgps, gps, none.
    #[arg(long, default_value = "fixed")]
    pub fix: String,
    /// Change the fix quality at a time: `T=QUALITY` (seconds; repeatable), e.g.
    /// `--fix-at 10=float --fix-at 20=none`.
    #[arg(long = "fix-at", value_name = "T=QUALITY")]
    pub fix_at: Vec<String>,
    /// Silence the GPS stream: `START:DURATION` in seconds (repeatable).
    #[arg(long = "gps-silent", value_name = "START:DURATION")]
    pub gps_silent: Vec<String>,
    /// Insert bursts of random bytes between NMEA sentences, this many per second on average.
    #[arg(long, default_value_t = 0.0)]
    pub noise_bursts_per_s: f64,
    /// Corrupt one character of this many sentences per second on average (wrong checksum).
    #[arg(long, default_value_t = 0.0)]
    pub corrupt_per_s: f64,
    /// Insert this many over-long lines (170 characters) per second on average.
    #[arg(long, default_value_t = 0.0)]
    pub overlong_per_s: f64,
    /// Unplug the GPS port (close the terminal, remove the symlink): `START:DURATION`
    /// (repeatable).
    #[arg(long = "gps-unplug", value_name = "START:DURATION")]
    pub gps_unplug: Vec<String>,
    /// Unplug the motor port (close the terminal, remove the symlink): `START:DURATION`
    /// (repeatable).
    #[arg(long = "motor-unplug", value_name = "START:DURATION")]
    pub motor_unplug: Vec<String>,
    /// Also send HDT (true heading, as a dual-antenna receiver).
    #[arg(long)]
    pub hdt: bool,
    /// Also send VTG.
    #[arg(long)]
    pub vtg: bool,
    /// Do not send GST.
    #[arg(long)]
    pub no_gst: bool,
    /// Write the plant's truth at every GPS epoch to this CSV file at the end.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Send times from `sim.epoch_unix_s` on (as `furrow sim`) instead of the system clock's
    /// UTC (as a real receiver, which `furrow run` with `hw.kind = "serial"` expects).
    #[arg(long)]
    pub sim_epoch: bool,
}

fn quality(s: &str) -> Result<FixQuality> {
    Ok(match s {
        "fixed" | "rtk" | "4" => FixQuality::RtkFixed,
        "float" | "5" => FixQuality::RtkFloat,
        "dgps" | "2" => FixQuality::Dgps,
        "gps" | "1" => FixQuality::Gps,
        "none" | "0" => FixQuality::Invalid,
        _ => bail!("unknown fix quality {s:?}: use fixed, float, dgps, gps or none"),
    })
}

fn seconds(s: &str, what: &str) -> Result<f64> {
    match s.trim().parse::<f64>() {
        Ok(x) if x >= 0.0 && x.is_finite() => Ok(x),
        _ => bail!("{what}: {s:?} is not a time in seconds >= 0"),
    }
}

fn intervals(v: &[String], flag: &str) -> Result<Vec<(f64, f64)>> {
    v.iter()
        .map(|s| {
            let (a, d) = s
                .split_once(':')
                .with_context(|| format!("{flag} {s:?}: expected START:DURATION, e.g. 10:2"))?;
            Ok((seconds(a, flag)?, seconds(d, flag)?))
        })
        .collect()
}

/// Builds the emulator configuration from the arguments (everything checked before start).
fn build(args: &EmulateArgs) -> Result<EmulatorConfig> {
    let cfg = furrow_runtime::config::load(&args.config, &args.overrides)?;
    let mut e = EmulatorConfig::from_config(&cfg);
    e.step_hz = args.step_hz;
    e.duration_s = args.duration;
    e.quality = quality(&args.fix).context("--fix")?;
    e.faults.quality = args
        .fix_at
        .iter()
        .map(|s| {
            let (t, q) = s
                .split_once('=')
                .with_context(|| format!("--fix-at {s:?}: expected T=QUALITY, e.g. 10=float"))?;
            Ok((
                seconds(t, "--fix-at")?,
                quality(q.trim()).context("--fix-at")?,
            ))
        })
        .collect::<Result<_>>()?;
    e.faults.gps_silent = intervals(&args.gps_silent, "--gps-silent")?;
    e.faults.motor_unplug = intervals(&args.motor_unplug, "--motor-unplug")?;
    e.faults.noise_bursts_per_s = args.noise_bursts_per_s;
    e.faults.corrupt_per_s = args.corrupt_per_s;
    e.faults.overlong_per_s = args.overlong_per_s;
    e.faults.gps_unplug = intervals(&args.gps_unplug, "--gps-unplug")?;
    e.sentences.hdt = args.hdt;
    e.sentences.vtg = args.vtg;
    e.sentences.gst = !args.no_gst;
    e.utc_now = !args.sim_epoch;
    e.validate()
        .map_err(|m| anyhow::anyhow!("{}: {m}", args.config.display()))?;
    Ok(e)
}

fn write_truth(path: &Path, s: &Summary) -> Result<()> {
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path)
            .with_context(|| format!("cannot create the truth file {}", path.display()))?,
    );
    writeln!(f, "t_s,unix_s,x_m,y_m,theta_rad,quality,sent")?;
    for r in &s.truth {
        writeln!(
            f,
            "{},{:.3},{},{},{},{},{}",
            r.t_s,
            r.unix_s,
            r.x,
            r.y,
            r.theta,
            r.quality.code(),
            r.sent as u8
        )?;
    }
    f.flush()
        .with_context(|| format!("cannot write the truth file {}", path.display()))
}

/// Runs `furrow emulate`.
pub fn run(args: EmulateArgs) -> Result<()> {
    let cfg = build(&args)?;
    let dir = args.dir.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("furrow-emulate-{}", std::process::id()))
    });
    let stop = emulator::stop_on_signals().map_err(anyhow::Error::msg)?;
    let summary = emulator::run(&cfg, &dir, &stop, |p| {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "gps {}", p.gps.display());
        let _ = writeln!(out, "motor {}", p.motor.display());
        let _ = out.flush();
        eprintln!(
            "furrow emulate: gps {} -> {}, motor {} -> {} (ODrive ASCII: axis0 left, axis1 \
             right mirrored); stop with Ctrl-C",
            p.gps.display(),
            p.gps_tty.display(),
            p.motor.display(),
            p.motor_tty.display()
        );
    })
    .map_err(anyhow::Error::msg)?;
    if let Some(t) = &args.truth {
        write_truth(t, &summary)?;
    }
    eprintln!(
        "furrow emulate: {:.1} s, {} steps ({} late); GPS {} epochs sent, {} silenced, {} lost \
         unplugged ({} unplugs), {} bytes unread by the client, {} noise bursts, {} corrupted \
         sentences, {} over-long lines; motor {} lines, {} velocity commands, {} unplugs, {} \
         watchdog stops",
        summary.sim_time_s,
        summary.steps,
        summary.overruns,
        summary.epochs_sent,
        summary.epochs_silenced,
        summary.epochs_unplugged,
        summary.gps_unplugs,
        summary.gps_bytes_dropped,
        summary.noise_bursts,
        summary.corrupted,
        summary.overlong,
        summary.motor_lines,
        summary.device.velocity_commands,
        summary.motor_unplugs,
        summary.device.watchdog_expiries
    );
    Ok(())
}
