//! What a report says: the tables and plots of one run, and the comparison of several.

use super::analyze::RunReport;
use super::doc::{num, opt, Block};
use super::plots::{chart, histogram, series, time_chart, Series, PALETTE};
use crate::fits::lsq::LinearFit;
use crate::fits::{lateral_slip, Outcome};
use crate::frame::{f64s, u64s};
use crate::metrics::error_stats::ErrorStats;
use crate::metrics::field_job::{self, FieldJob};
use crate::metrics::groups::Group;
use crate::metrics::ErrorSet;
use furrow_control::config::ControllerConfig;
use furrow_control::msg::topic;

fn s(x: &str) -> String {
    x.to_string()
}

/// A short name of a run: the file name and the run id.
pub fn label(r: &RunReport) -> String {
    let f = r
        .log
        .path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    format!("{f} ({})", &r.run_id[..8])
}

/// The gains a controller config sets, `k1=50 k2=1 ...`, in a fixed order.
pub fn gains(c: &ControllerConfig) -> String {
    let mut out = Vec::new();
    let f = [
        ("k1", c.k1),
        ("k2", c.k2),
        ("k3", c.k3),
        ("phi", c.phi),
        ("c", c.c),
        ("kx", c.kx),
        ("ky", c.ky),
        ("ktheta", c.ktheta),
        ("lookahead_min_m", c.lookahead_min_m),
        ("lookahead_time_s", c.lookahead_time_s),
        ("k", c.k),
        ("k_soft", c.k_soft),
        ("k_yaw", c.k_yaw),
    ];
    for (n, v) in f {
        if let Some(v) = v {
            out.push(format!("{n}={}", num(v)));
        }
    }
    if let Some(sw) = c.switching {
        out.push(format!("switching={}", format!("{sw:?}").to_lowercase()));
    }
    if out.is_empty() {
        "defaults".into()
    } else {
        out.join(" ")
    }
}

fn stats_row(name: &str, e: &ErrorStats) -> Vec<String> {
    vec![
        s(name),
        e.n.to_string(),
        num(e.bias),
        num(e.std),
        num(e.rms),
        num(e.p50_abs),
        num(e.p95_abs),
        num(e.max_abs),
    ]
}

fn error_table(e: &ErrorSet) -> Block {
    Block::Table {
        header: [
            "error", "n", "bias", "std", "RMS", "abs p50", "abs p95", "abs max",
        ]
        .map(s)
        .to_vec(),
        rows: vec![
            stats_row("cross-track (m)", &e.cross_track_m),
            stats_row("along-track (m)", &e.along_track_m),
            stats_row("heading (rad)", &e.heading_rad),
            stats_row("position (m)", &e.position_m),
        ],
    }
}

fn group_table(what: &str, g: &[Group]) -> Block {
    Block::Table {
        header: span_header(what, &["heading RMS", "along-track bias"]),
        rows: g
            .iter()
            .map(|g| {
                let e = &g.errors;
                let mut row = span_row(g.index, g.t_start_s, g.t_end_s, &e.cross_track_m);
                row.extend([num(e.heading_rad.rms), num(e.along_track_m.bias)]);
                row
            })
            .collect(),
    }
}

/// The header of [`span_row`]s, with `more` columns after them.
fn span_header(what: &str, more: &[&str]) -> Vec<String> {
    let cols = [
        "from (s)",
        "to (s)",
        "cross-track bias",
        "std",
        "abs p95",
        "abs max",
    ];
    std::iter::once(what)
        .chain(cols)
        .chain(more.iter().copied())
        .map(s)
        .collect()
}

/// A lap's, segment's or pass's row: its number, time span and cross-track statistics.
fn span_row(index: impl ToString, t0: f64, t1: f64, e: &ErrorStats) -> Vec<String> {
    vec![
        index.to_string(),
        num(t0),
        num(t1),
        num(e.bias),
        num(e.std),
        num(e.p95_abs),
        num(e.max_abs),
    ]
}

/// The field job's section: coverage and pass-to-pass facts, a row per pass and per turn.
fn field_job_blocks(level: u8, j: &FieldJob, out: &mut Vec<Block>) {
    let c = &j.coverage;
    let p = &j.pass_to_pass_m;
    out.push(Block::Heading(level, "Field job".into()));
    out.push(Block::List(vec![
        format!(
            "coverage of the worked strip ({} m²): {} % covered, {} % overlapped ({} % planned), {} m² of gaps in {} pieces",
            num(c.field_m2),
            num(c.covered_pct),
            num(c.overlapped_pct),
            num(c.planned_overlap_pct),
            num(c.gap_m2),
            c.gaps.len()
        ),
        format!(
            "pass to pass (driven minus planned spacing, every {} m): bias {} m, std {} m, |e| p95 {} m, max {} m over {} stations",
            field_job::STATION_M,
            num(p.bias),
            num(p.std),
            num(p.p95_abs),
            num(p.max_abs),
            p.n
        ),
    ]));
    if let Some(h) = &j.headland {
        out.push(Block::List(vec![format!(
            "coverage of the headland by its passes ({} m²): {} % covered, {} m² of gaps in {} pieces",
            num(h.band_m2),
            num(h.covered_pct),
            num(h.gap_m2),
            h.gaps.len()
        )]));
    }
    for (name, passes) in [("pass", &j.passes), ("headland pass", &j.headland_passes)] {
        if passes.is_empty() {
            continue;
        }
        out.push(Block::Table {
            header: span_header(name, &[]),
            rows: passes
                .iter()
                .map(|p| span_row(p.index, p.t_start_s, p.t_end_s, &p.cross_track_m))
                .collect(),
        });
    }
    out.push(Block::Table {
        header: [
            "turn after",
            "shape",
            "duration (s)",
            "max deviation (m)",
            "saturated",
        ]
        .map(s)
        .to_vec(),
        rows: j
            .turns
            .iter()
            .map(|t| {
                vec![
                    format!("{} {}", t.after.replace('_', " "), t.after_pass),
                    s(t.shape),
                    num(t.duration_s),
                    num(t.max_deviation_m),
                    format!("{} %", num(100.0 * t.saturated_fraction)),
                ]
            })
            .collect(),
    });
}

fn fit_rows(name: &str, f: &LinearFit, rows: &mut Vec<Vec<String>>) {
    for (i, t) in f.terms.iter().enumerate() {
        rows.push(vec![
            s(name),
            t.clone(),
            num(f.coefficients[i]),
            num(f.std_errors[i]),
            num(f.r_squared),
            f.n.to_string(),
            num(f.residual_rms),
            num(f.residual_max_abs),
        ]);
    }
}

fn fits_blocks(r: &RunReport, out: &mut Vec<Block>) {
    let f = &r.fits;
    out.push(Block::Heading(2, "Fits".into()));
    let mut rows = Vec::new();
    let mut failed = Vec::new();
    match &f.lateral_slip {
        Outcome::Fitted(l) => fit_rows("side-slip angle β (rad)", &l.fit, &mut rows),
        Outcome::Failed { error } => failed.push(error.clone()),
    }
    match &f.longitudinal_slip {
        Outcome::Fitted(l) => {
            for (w, ws) in [("left", &l.left), ("right", &l.right)] {
                fit_rows(&format!("slip ratio {w} (mean)"), &ws.mean, &mut rows);
                match &ws.vs_accel_speed {
                    Some(fa) => fit_rows(&format!("slip ratio {w}"), fa, &mut rows),
                    None => failed.push(format!(
                        "slip ratio {w} against acceleration and speed: {}",
                        ws.vs_accel_speed_error.clone().unwrap_or_default()
                    )),
                }
            }
        }
        Outcome::Failed { error } => failed.push(error.clone()),
    }
    match &f.kinematic_calibration {
        Outcome::Fitted(c) => {
            fit_rows("GPS speed", &c.speed_fit, &mut rows);
            fit_rows("yaw rate", &c.yaw_rate_fit, &mut rows);
        }
        Outcome::Failed { error } => failed.push(error.clone()),
    }
    out.push(Block::Table {
        header: [
            "model",
            "term",
            "coefficient",
            "std error",
            "R²",
            "n",
            "residual RMS",
            "residual max",
        ]
        .map(s)
        .to_vec(),
        rows,
    });
    let mut items = Vec::new();
    if let Some(l) = f.lateral_slip.fitted() {
        items.push(format!(
            "side-slip gain `k·g = −c₁` = {} ± {} rad per m/s² (plant: `β = −k·g·|v|·ω`)",
            num(l.side_slip_gain_rad_per_mps2),
            num(l.side_slip_gain_std_error)
        ));
    }
    if let Some(c) = f.kinematic_calibration.fitted() {
        items.push(format!(
            "odometry calibration: wheel radius × {} ± {}, track width × {} ± {} (enter `robot.wheel_radius_m = {}`, `robot.track_width_m = {}`)",
            num(c.wheel_radius_multiplier),
            num(c.wheel_radius_multiplier_std_error),
            num(c.track_width_multiplier),
            num(c.track_width_multiplier_std_error),
            num(r.run.config.robot.wheel_radius_m * c.wheel_radius_multiplier),
            num(r.run.config.robot.track_width_m * c.track_width_multiplier),
        ));
    }
    if let Some(d) = &f.cross_track_distribution {
        items.push(format!(
            "cross-track distribution: normal mean {} std {} (AIC {}); Student-t location {} scale {} ν {} (AIC {}); chosen: {}",
            num(d.normal.mean),
            num(d.normal.std),
            num(d.normal.aic),
            num(d.student_t.location),
            num(d.student_t.scale),
            num(d.student_t.dof),
            num(d.student_t.aic),
            d.chosen
        ));
    }
    if let Some(a) = &f.cross_track_autocorrelation {
        items.push(format!(
            "cross-track autocorrelation: falls below 1/e after {} s; integrated time {} s ({} effectively independent samples)",
            opt(a.decorrelation_time_s),
            num(a.integrated_time_s),
            num(a.effective_samples)
        ));
    }
    for e in failed {
        items.push(format!("not fitted: {e}"));
    }
    out.push(Block::List(items));
}

fn sim_summary_table(r: &RunReport) -> Block {
    let m = &r.summary;
    let row = |n: &str, a: &furrow_log::stats::AbsStats| {
        vec![s(n), num(a.max), num(a.mean), num(a.rms), num(a.p95)]
    };
    Block::Table {
        header: ["|error| (as `furrow sim`)", "max", "mean", "RMS", "p95"]
            .map(s)
            .to_vec(),
        rows: vec![
            row("position (m)", &m.position_error_m),
            row("cross-track (m)", &m.cross_track_error_m),
            row("heading θ_e (rad)", &m.heading_error_rad),
        ],
    }
}

/// Plots of one run.
fn plots(r: &RunReport, out: &mut Vec<Block>) {
    let a = &r.aligned;
    // Path vs reference: the path sampled over the range the reference covered.
    let (s0, s1) = a
        .ref_s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let len = r.run.path.length();
    let (s0, s1) = if r.run.path.is_closed() {
        (0.0, len)
    } else {
        (s0.min(0.0), s1.max(len))
    };
    let (px, py): (Vec<f64>, Vec<f64>) = (0..=1000)
        .map(|i| {
            let p = r.run.path.at(s0 + (s1 - s0) * i as f64 / 1000.0);
            (p.x, p.y)
        })
        .unzip();
    let mut map = vec![
        series("reference path", &px, &py, PALETTE[0], false),
        series(
            &format!("robot ({})", r.source.name()),
            &a.x,
            &a.y,
            PALETTE[1],
            false,
        ),
    ];
    if let Some(g) = r.log.channel(topic::GPS) {
        if let (Ok(e), Ok(n)) = (f64s(g, topic::GPS, "east"), f64s(g, topic::GPS, "north")) {
            map.push(series("GPS fixes", &e, &n, PALETTE[2], true));
        }
    }
    out.push(Block::Svg(chart(
        "Path and robot",
        "east (m)",
        "north (m)",
        &map,
        true,
    )));
    out.push(Block::Svg(time_chart(
        "Errors against the path",
        "m",
        &[
            series("cross-track", &a.t, &a.cross_track, PALETTE[0], false),
            series("along-track", &a.t, &a.along_track, PALETTE[1], false),
        ],
        &r.spans,
    )));
    out.push(Block::Svg(time_chart(
        "Heading error against the path",
        "rad",
        &[series("heading", &a.t, &a.heading_error, PALETTE[2], false)],
        &r.spans,
    )));
    let settled: Vec<f64> = (0..a.len())
        .filter(|&i| a.t[i] >= r.tracking.settle_s)
        .map(|i| a.cross_track[i])
        .collect();
    let dist = r.fits.cross_track_distribution;
    let density = dist.map(|d| move |x: f64| d.density(x));
    out.push(Block::Svg(histogram(
        "Cross-track error after the settle time, with the fitted density",
        "cross-track (m)",
        "m",
        &settled,
        density.as_ref().map(|f| f as &dyn Fn(f64) -> f64),
    )));
    if let Some(l) = r.fits.lateral_slip.fitted() {
        let (x, y) = lateral_slip::points(&r.intervals, l.min_speed_mps);
        let (lo, hi) = x
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let c = &l.fit.coefficients;
        out.push(Block::Svg(chart(
            "Side slip against lateral acceleration",
            "|v|·ω (m/s²)",
            "β = course − heading (rad)",
            &[
                series("GPS intervals", &x, &y, PALETTE[0], true),
                series(
                    "fit",
                    &[lo, hi],
                    &[c[0] + c[1] * lo, c[0] + c[1] * hi],
                    PALETTE[1],
                    false,
                ),
            ],
            false,
        )));
    }
    let sat: Vec<f64> = a
        .saturated
        .iter()
        .map(|&b| if b { 1.0 } else { 0.0 })
        .collect();
    out.push(Block::Svg(time_chart(
        "Applied commands and saturation",
        "m/s, rad/s, saturated (0/1)",
        &[
            series("v", &a.t, &a.cmd_v, PALETTE[0], false),
            series("ω", &a.t, &a.cmd_omega, PALETTE[1], false),
            series("saturated", &a.t, &sat, PALETTE[3], false),
        ],
        &r.spans,
    )));
    if let Some(g) = r.log.channel(topic::GPS) {
        if let (Ok(t), Ok(q), Ok(sg)) = (
            u64s(g, topic::GPS, "valid_ns"),
            f64s(g, topic::GPS, "quality"),
            f64s(g, topic::GPS, "sigma_m"),
        ) {
            let tt: Vec<f64> = t.iter().map(|&ns| r.run.t(ns)).collect();
            let sg_cm: Vec<f64> = sg.iter().map(|v| v * 100.0).collect();
            out.push(Block::Svg(time_chart(
                "GPS fix quality (4 = RTK fixed, 0 = none) and σ",
                "quality code, σ (cm)",
                &[
                    series("quality", &tt, &q, PALETTE[2], false),
                    series("σ (cm)", &tt, &sg_cm, PALETTE[4], false),
                ],
                &r.spans,
            )));
        }
    }
}

/// The blocks of one run.
pub fn run_blocks(r: &RunReport, level: u8, with_plots: bool) -> Vec<Block> {
    let c = &r.run.config;
    let m = &r.summary;
    let mut out = vec![Block::Heading(level, format!("Run {}", label(r)))];
    let mut facts = vec![
        format!("robot `{}`, controller `{}` ({})", c.robot.name, m.controller, gains(&c.controller)),
        format!("reference `{}`, timing `{}`; errors of the {} pose", m.reference, m.timing, r.source.name()),
        format!(
            "{} samples over {} s; statistics after the settle time {} s ({} samples)",
            m.steps,
            num(m.duration_s),
            num(m.settle_s),
            m.samples_after_settle
        ),
        format!(
            "settling time (|cross-track| < {} m from then on): {}",
            num(r.tracking.settle_band_m),
            r.tracking.settling_time_s.map_or("not settled".into(), |t| format!("{} s", num(t)))
        ),
        format!(
            "final error x_e {} m, y_e {} m, θ_e {} rad; commands: max |v| {} m/s, max |ω| {} rad/s, saturated {} % of the time",
            num(m.final_error.x_e),
            num(m.final_error.y_e),
            num(m.final_error.theta_e),
            num(m.command.max_abs_v),
            num(m.command.max_abs_omega),
            num(100.0 * m.command.saturated_fraction)
        ),
        format!("run id `{}` (FNV-1a 64 of the log's bytes); {} messages read", r.run_id, r.log.messages),
    ];
    for sp in &r.spans {
        facts.push(format!(
            "field event {}: {} from {} s to {} s (shaded in the time plots)",
            sp.index,
            sp.label,
            num(sp.start_s),
            num(sp.end_s)
        ));
    }
    for w in &r.warnings {
        facts.push(format!("warning: {w}"));
    }
    out.push(Block::List(facts));
    out.push(Block::Heading(
        level + 1,
        "Tracking error against the path (after the settle time)".into(),
    ));
    out.push(error_table(&r.tracking.all));
    out.push(sim_summary_table(r));
    if !r.tracking.laps.is_empty() {
        out.push(Block::Heading(level + 1, "Per lap".into()));
        out.push(group_table("lap", &r.tracking.laps));
    }
    if !r.tracking.segments.is_empty() {
        out.push(Block::Heading(
            level + 1,
            "Per segment (waypoint i to i + 1)".into(),
        ));
        out.push(group_table("segment", &r.tracking.segments));
    }
    if let Some(j) = &r.tracking.field_job {
        field_job_blocks(level + 1, j, &mut out);
    }
    let mut fits = Vec::new();
    fits_blocks(r, &mut fits);
    if let Block::Heading(_, t) = &fits[0] {
        fits[0] = Block::Heading(level + 1, t.clone());
    }
    out.extend(fits);
    out.push(Block::Heading(level + 1, "Channels".into()));
    out.push(Block::Table {
        header: ["topic", "schema", "messages", "fields"].map(s).to_vec(),
        rows: r
            .log
            .channels
            .values()
            .map(|c| {
                vec![
                    format!("`{}`", c.topic),
                    c.schema.clone(),
                    c.messages.to_string(),
                    c.fields.to_string(),
                ]
            })
            .collect(),
    });
    if with_plots {
        plots(r, &mut out);
    }
    out
}

/// The comparison of several runs: one row per run, and overlaid plots.
pub fn comparison_blocks(runs: &[RunReport]) -> Vec<Block> {
    let mut out = vec![Block::Heading(2, "Comparison".into())];
    out.push(Block::Table {
        header: [
            "run",
            "robot",
            "controller",
            "gains",
            "settle (s)",
            "cross-track bias",
            "std",
            "abs p95",
            "abs max",
            "heading RMS",
            "position max",
            "settling time (s)",
            "saturated %",
        ]
        .map(s)
        .to_vec(),
        rows: runs
            .iter()
            .map(|r| {
                let e = &r.tracking.all;
                vec![
                    label(r),
                    r.run.config.robot.name.clone(),
                    r.summary.controller.clone(),
                    gains(&r.run.config.controller),
                    num(r.tracking.settle_s),
                    num(e.cross_track_m.bias),
                    num(e.cross_track_m.std),
                    num(e.cross_track_m.p95_abs),
                    num(e.cross_track_m.max_abs),
                    num(e.heading_rad.rms),
                    num(e.position_m.max_abs),
                    opt(r.tracking.settling_time_s),
                    num(100.0 * r.summary.command.saturated_fraction),
                ]
            })
            .collect(),
    });
    let ct: Vec<Series> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            series(
                &label(r),
                &r.aligned.t,
                &r.aligned.cross_track,
                PALETTE[i % PALETTE.len()],
                false,
            )
        })
        .collect();
    out.push(Block::Svg(chart(
        "Cross-track error, all runs",
        "t (s)",
        "m",
        &ct,
        false,
    )));
    let paths: Vec<Series> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            series(
                &label(r),
                &r.aligned.x,
                &r.aligned.y,
                PALETTE[i % PALETTE.len()],
                false,
            )
        })
        .collect();
    out.push(Block::Svg(chart(
        "Robot paths, all runs",
        "east (m)",
        "north (m)",
        &paths,
        true,
    )));
    out
}
