//! `furrow plan CONFIG [--out DIR] [--set K=V]...`: the route of a field job as files.

use std::path::PathBuf;

use anyhow::Context;
use furrow_control::config::ReferenceKind;
use furrow_control::geodesy::LocalFrame;
use furrow_control::reference::Path;
use furrow_control::route::{ab, export, SegmentKind};

/// Arguments of `furrow plan`.
#[derive(clap::Args)]
pub struct PlanArgs {
    /// The scenario (TOML) with a [field] section, e.g. configs/field-ab.toml.
    config: PathBuf,
    /// Output directory (created if missing): route.geojson, route.svg, route.mcap.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Override a config field, e.g. --set field.passes=6 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Runs `furrow plan`.
pub fn run(a: PlanArgs) -> anyhow::Result<()> {
    let origin = a.config.display().to_string();
    let cfg = furrow_control::config::load(&a.config, &a.set)?;
    let field = cfg.field.as_ref().ok_or_else(|| {
        anyhow::anyhow!("{origin}: no [field] section to plan (see docs/config.md, [field])")
    })?;
    let plan = ab::plan(field, &cfg.robot, cfg.reference.correction_margin)
        .map_err(|e| e.within(origin.as_str()))?;
    if cfg.reference.kind != ReferenceKind::Route {
        eprintln!(
            "note: {origin} has reference.kind = \"{}\"; set it to \"route\" to drive this plan",
            cfg.reference.kind.name()
        );
    }
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create the output directory {}", a.out.display()))?;
    let frame = LocalFrame::new(
        cfg.gps.origin_lat_deg,
        cfg.gps.origin_lon_deg,
        cfg.gps.origin_alt_m,
    );
    let gj = a.out.join("route.geojson");
    let text = format!("{:#}\n", export::geojson(&plan, &frame));
    std::fs::write(&gj, text).with_context(|| format!("cannot write {}", gj.display()))?;
    let svg = a.out.join("route.svg");
    std::fs::write(&svg, export::svg(&plan))
        .with_context(|| format!("cannot write {}", svg.display()))?;
    // The Foxglove scene: one message, at the config's epoch.
    let scene_path = a.out.join("route.mcap");
    let ns = cfg.sim.epoch_unix_s.saturating_mul(1_000_000_000);
    furrow_log::views::write_route_scene(&scene_path, &plan, ns)?;
    let mut shapes = std::collections::BTreeMap::new();
    let mut headland = 0;
    for g in plan.route.segments() {
        match g.kind {
            SegmentKind::Turn(shape) => *shapes.entry(shape.name()).or_insert(0) += 1,
            SegmentKind::Bypass => *shapes.entry("bypass").or_insert(0) += 1,
            SegmentKind::Headland => headland += 1,
            SegmentKind::Pass => {}
        }
    }
    let turns: Vec<String> = shapes.iter().map(|(k, n)| format!("{n} {k}")).collect();
    let start = plan.route.at(0.0);
    println!(
        "{} passes {:.3} m apart{}, turns of radius {:.3} m ({}); route {:.1} m from ({:.3}, \
         {:.3}) heading {:.2} deg ([start]); wrote {}, {} and {}",
        plan.passes.len(),
        plan.spacing,
        if headland > 0 {
            format!(" and {headland} around the headland")
        } else {
            String::new()
        },
        plan.radius,
        if turns.is_empty() {
            "none".to_string()
        } else {
            turns.join(", ")
        },
        plan.route.length(),
        start.x,
        start.y,
        start.heading.to_degrees(),
        gj.display(),
        svg.display(),
        scene_path.display()
    );
    Ok(())
}
