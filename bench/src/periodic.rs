//! `furrow bench loop`: how late a periodic loop wakes up, at 100 Hz and 1 kHz, with and
//! without SCHED_FIFO + mlockall, and with normal scheduling but a 1 ns timer slack (the
//! kernel rounds a normal thread's sleeps up by its slack, 50 µs by default; real-time threads
//! have none), to tell that part of the lateness from the rest.
//!
//! Each variant runs in its own child (`furrow bench loop-worker`), since SCHED_FIFO and
//! mlockall stay with a process. The loop is hw-io's: `clock_nanosleep` to absolute
//! CLOCK_MONOTONIC deadlines, no work. Lateness = wake-up time − deadline; a deadline miss is a
//! wake-up at or after the next period's deadline (that period's tick would be late).

use crate::error::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::process::{Command, Stdio};

use furrow_control::config::RtSettings;

use super::stats::{histogram, Bucket, Stats};
use super::table::{us, Table};
use super::{Report, Target};
use furrow_runtime::clock::{monotonic_ns, sleep_until};

/// Default periods at 1 kHz per variant (15 s); the 100 Hz runs last as long.
pub const DEFAULT_SAMPLES: u64 = 15_000;
/// SCHED_FIFO priority of the real-time variant: above every normal thread, below the
/// kernel's own real-time threads (50 for threaded interrupts).
const FIFO_PRIORITY: i32 = 40;

/// (SCHED_FIFO + mlockall, timer slack, name) of each variant, per rate.
const VARIANTS: [(bool, Option<u64>, &str); 3] = [
    (false, None, "normal scheduling"),
    (false, Some(1), "normal scheduling, timer slack 1 ns"),
    (true, None, "SCHED_FIFO + mlockall"),
];

/// What the hidden `furrow bench loop-worker --hz H --periods N [--rt] [--slack-ns NS]`
/// measures.
#[derive(Debug, Clone)]
pub struct WorkerOptions {
    pub hz: u64,
    pub periods: u64,
    /// Ask for SCHED_FIFO and mlockall first.
    pub rt: bool,
    /// Set the timer slack (prctl PR_SET_TIMERSLACK) to this many ns first.
    pub slack_ns: Option<u64>,
}

/// What one worker measured (its stdout, JSON).
#[derive(Debug, Serialize, Deserialize)]
pub struct LoopResult {
    pub hz: u64,
    pub periods: u64,
    pub rt_requested: bool,
    /// The timer slack set, if any (ns).
    pub timer_slack_ns: Option<u64>,
    pub sched_fifo_granted: bool,
    pub mlockall_granted: bool,
    pub lateness: Stats,
    pub histogram: Vec<Bucket>,
    pub deadline_misses: u64,
}

fn locked_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmLck:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// `furrow bench loop-worker`.
pub fn worker(a: WorkerOptions) -> Result<()> {
    if a.hz == 0 || a.periods == 0 {
        bail!("loop-worker: --hz and --periods must be at least 1");
    }
    let fifo = if a.rt {
        let rt = RtSettings {
            sched_fifo_priority: Some(FIFO_PRIORITY),
            mlockall: Some(true),
            cpu: None,
        };
        furrow_runtime::realtime::apply("bench loop", &rt)
    } else {
        false
    };
    if let Some(ns) = a.slack_ns {
        // SAFETY: prctl with an integer argument; affects this thread's timers only.
        if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong) } != 0 {
            bail!(
                "loop-worker: PR_SET_TIMERSLACK refused: {}",
                std::io::Error::last_os_error()
            );
        }
    }
    let period = 1_000_000_000 / a.hz;
    // Touched before the loop, so the loop itself never faults a page in.
    let mut late = vec![0u64; a.periods as usize];
    let mut misses = 0;
    let mut deadline = monotonic_ns() + period;
    for l in late.iter_mut() {
        sleep_until(deadline);
        let now = monotonic_ns();
        *l = now.saturating_sub(deadline);
        if *l >= period {
            misses += 1;
        }
        deadline += period;
    }
    let r = LoopResult {
        hz: a.hz,
        periods: a.periods,
        rt_requested: a.rt,
        timer_slack_ns: a.slack_ns,
        sched_fifo_granted: fifo,
        mlockall_granted: a.rt && locked_kb() > 0,
        histogram: histogram(&late),
        lateness: Stats::of_ns(&mut late).context("no periods")?,
        deadline_misses: misses,
    };
    println!("{}", serde_json::to_string(&r)?);
    Ok(())
}

fn run_worker(hz: u64, periods: u64, rt: bool, slack: Option<u64>) -> Result<LoopResult> {
    let exe = std::env::current_exe().context("cannot find the furrow executable")?;
    let mut c = Command::new(exe);
    c.args(["bench", "loop-worker", "--hz", &hz.to_string()]);
    c.args(["--periods", &periods.to_string()]);
    if rt {
        c.arg("--rt");
    }
    if let Some(ns) = slack {
        c.args(["--slack-ns", &ns.to_string()]);
    }
    let o = c
        .stderr(Stdio::inherit())
        .output()
        .context("cannot start the loop worker")?;
    if !o.status.success() {
        bail!("the {hz} Hz loop worker failed ({})", o.status);
    }
    serde_json::from_slice(&o.stdout).context("the loop worker's output is not its JSON result")
}

/// `furrow bench loop`.
pub fn run(samples: Option<u64>) -> Result<Report> {
    let n = samples.unwrap_or(DEFAULT_SAMPLES);
    let mut results = Vec::new();
    for (hz, periods) in [(100, (n / 10).max(1)), (1000, n)] {
        for (rt, slack, what) in VARIANTS {
            eprintln!("loop: {hz} Hz, {periods} periods, {what}");
            results.push(run_worker(hz, periods, rt, slack)?);
        }
    }
    let mut table = Table::percentiles("wake-up lateness (µs)");
    for r in &results {
        let sched = match (r.rt_requested, r.sched_fifo_granted, r.mlockall_granted) {
            (false, _, _) if r.timer_slack_ns.is_some() => "normal, timer slack 1 ns".to_string(),
            (false, _, _) => "normal".to_string(),
            (true, f, m) => format!(
                "SCHED_FIFO {} + mlockall {}",
                if f { "granted" } else { "refused" },
                if m { "granted" } else { "refused" }
            ),
        };
        let mut cells = vec![format!("{} Hz, {sched}", r.hz), r.periods.to_string()];
        cells.extend(r.lateness.row().iter().map(|&v| us(v)));
        cells.push(format!(
            "{} ({:.3} %)",
            r.deadline_misses,
            100.0 * r.deadline_misses as f64 / r.periods as f64
        ));
        table.row(cells);
    }
    let mut hist = Table::new(&[
        "lateness ≤ (µs)",
        "100 Hz",
        "slack 1 ns",
        "RT",
        "1 kHz",
        "slack 1 ns",
        "RT",
    ]);
    for (i, b) in results[0].histogram.iter().enumerate() {
        let mut cells = vec![b.le_us.map_or("more".into(), |v| format!("{v}"))];
        cells.extend(results.iter().map(|r| r.histogram[i].count.to_string()));
        hist.row(cells);
    }
    // The 1 kHz loop as hw-io runs it by default: normal scheduling, default slack.
    let khz = &results[VARIANTS.len()];
    let targets = vec![Target::at_most(
        "1 kHz loop deadline misses without SCHED_FIFO (%)",
        0.1,
        100.0 * khz.deadline_misses as f64 / khz.periods as f64,
        "%",
    )];
    let text = format!(
        "clock_nanosleep(TIMER_ABSTIME) loop, no work; miss = woke after the next deadline\n{}\n{}",
        table.render(),
        hist.render()
    );
    Ok(Report {
        name: "loop",
        text,
        results: json!({ "variants": results }),
        targets,
    })
}
