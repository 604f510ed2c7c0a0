//! `furrow emulate`: the simulated robot behind pseudo-terminals.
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

use std::io::Write;
use std::path::PathBuf;

use furrow_control::Scenario;
use furrow_hw_io::emulator::{self, options::EmulateOptions};

/// Arguments of `furrow emulate`.
#[derive(clap::Args)]
pub struct EmulateArgs {
    /// The scenario (TOML): robot, plant, `[gps]`, `[encoders]`, `[start]`, `sim.seed`.
    config: PathBuf,
    /// Directory of the device symlinks `gps` and `motor` (default: a new one under the
    /// system's temporary directory).
    #[arg(long)]
    dir: Option<PathBuf>,
    /// Stop after this many seconds (default: run until SIGINT or SIGTERM).
    #[arg(long)]
    duration: Option<f64>,
    /// Override a config field (`--set gps.noise_sigma_m=0.05`), as in `furrow sim`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// Plant steps per second.
    #[arg(long, default_value_t = 100.0)]
    step_hz: f64,
    /// Fix quality at the start: fixed, float, dgps, gps, none.
    #[arg(long, default_value = "fixed")]
    fix: String,
    /// Change the fix quality at a time: `T=QUALITY` (seconds; repeatable), e.g.
    /// `--fix-at 10=float --fix-at 20=none`.
    #[arg(long = "fix-at", value_name = "T=QUALITY")]
    fix_at: Vec<String>,
    /// Silence the GPS stream: `START:DURATION` in seconds (repeatable).
    #[arg(long = "gps-silent", value_name = "START:DURATION")]
    gps_silent: Vec<String>,
    /// Insert bursts of random bytes between NMEA sentences, this many per second on average.
    #[arg(long, default_value_t = 0.0)]
    noise_bursts_per_s: f64,
    /// Corrupt one character of this many sentences per second on average (wrong checksum).
    #[arg(long, default_value_t = 0.0)]
    corrupt_per_s: f64,
    /// Insert this many over-long lines (170 characters) per second on average.
    #[arg(long, default_value_t = 0.0)]
    overlong_per_s: f64,
    /// Unplug the GPS port (close the terminal, remove the symlink): `START:DURATION`
    /// (repeatable).
    #[arg(long = "gps-unplug", value_name = "START:DURATION")]
    gps_unplug: Vec<String>,
    /// Unplug the motor port (close the terminal, remove the symlink): `START:DURATION`
    /// (repeatable).
    #[arg(long = "motor-unplug", value_name = "START:DURATION")]
    motor_unplug: Vec<String>,
    /// Also send HDT (true heading, as a dual-antenna receiver).
    #[arg(long)]
    hdt: bool,
    /// Also send VTG.
    #[arg(long)]
    vtg: bool,
    /// Do not send GST.
    #[arg(long)]
    no_gst: bool,
    /// Write the plant's truth at every GPS epoch to this CSV file at the end.
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Send times from `sim.epoch_unix_s` on (as `furrow sim`) instead of the system clock's
    /// UTC (as a real receiver, which `furrow run` with `hw.kind = "serial"` expects).
    #[arg(long)]
    sim_epoch: bool,
}

/// Runs `furrow emulate`.
pub fn run(a: EmulateArgs) -> anyhow::Result<()> {
    let opts = EmulateOptions {
        config: a.config,
        overrides: a.overrides,
        duration: a.duration,
        step_hz: a.step_hz,
        fix: a.fix,
        fix_at: a.fix_at,
        gps_silent: a.gps_silent,
        noise_bursts_per_s: a.noise_bursts_per_s,
        corrupt_per_s: a.corrupt_per_s,
        overlong_per_s: a.overlong_per_s,
        gps_unplug: a.gps_unplug,
        motor_unplug: a.motor_unplug,
        hdt: a.hdt,
        vtg: a.vtg,
        no_gst: a.no_gst,
        sim_epoch: a.sim_epoch,
    };
    let scenario = Scenario::load(&opts.config, &opts.overrides)?;
    let cfg = opts.build(&scenario)?;
    let dir = a.dir.unwrap_or_else(|| {
        std::env::temp_dir().join(format!("furrow-emulate-{}", std::process::id()))
    });
    let stop = emulator::stop_on_signals()?;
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
    })?;
    if let Some(t) = &a.truth {
        summary.write_truth_csv(t)?;
    }
    eprintln!("{}", summary.line());
    Ok(())
}
