//! `furrow report`: one or more logs → `report.md`, `report.html`, `summary.json` and Parquet.
//!
//! - [`analyze`]: one log read, aligned, measured and fitted;
//! - [`content`]: the tables and plots; [`doc`] renders them; [`plots`] draws the SVG;
//! - [`json`]: `summary.json`; [`parquet`]: the hive-layout tables.
//!
//! Every output is a function of the logs' bytes only (no time stamps, host names or paths
//! other than the logs' file names; sorted channel order; fixed number formatting), so the same
//! logs give byte-identical reports.

pub mod analyze;
pub mod command;
pub mod content;
pub mod doc;
pub mod json;
pub mod parquet;
pub mod plots;

use crate::error::Error;
use analyze::RunReport;
use doc::Block;
use std::path::Path;

/// Files written by [`write_report`], relative to the output directory, in order.
pub fn write_report(out: &Path, runs: &[RunReport]) -> Result<Vec<String>, Error> {
    if runs.is_empty() {
        return Err(Error::Output("no log to report on".into()));
    }
    std::fs::create_dir_all(out).map_err(|e| {
        Error::Output(format!(
            "cannot create the output directory {}: {e}",
            out.display()
        ))
    })?;
    // The tables on the other core, while the documents are made.
    let (tables, docs) = rayon::join(
        || -> Result<Vec<Vec<String>>, Error> {
            runs.iter().map(|r| parquet::write_run(out, r)).collect()
        },
        || documents(out, runs),
    );
    let (mut written, tables) = (docs?, tables?);
    // Staged tables join the dataset only once everything else is written.
    for (r, files) in runs.iter().zip(&tables) {
        parquet::place_run(out, r, files)?;
        let dir = parquet::run_dir(Path::new(""), r);
        written.extend(files.iter().map(|f| dir.join(f).display().to_string()));
    }
    Ok(written)
}

/// Writes the report's documents; returns their names.
fn documents(out: &Path, runs: &[RunReport]) -> Result<Vec<String>, Error> {
    let title = if runs.len() == 1 {
        format!("Furrow report: {}", content::label(&runs[0]))
    } else {
        format!("Furrow report: {} runs", runs.len())
    };
    let mut md_blocks: Vec<Block> = vec![Block::Heading(1, title.clone())];
    let mut html_blocks: Vec<Block> = vec![Block::Heading(1, title.clone())];
    if runs.len() > 1 {
        md_blocks.extend(content::comparison_blocks(runs));
        html_blocks.extend(content::comparison_blocks(runs));
    }
    for r in runs {
        md_blocks.extend(content::run_blocks(r, 2, false));
        html_blocks.extend(content::run_blocks(r, 2, true));
    }
    let mut written = Vec::new();
    let mut put = |name: &str, text: String| -> Result<(), Error> {
        let p = out.join(name);
        std::fs::write(&p, text)
            .map_err(|e| Error::Output(format!("cannot write {}: {e}", p.display())))?;
        written.push(name.to_string());
        Ok(())
    };
    put("report.md", doc::markdown(&md_blocks))?;
    put("report.html", doc::html(&title, &html_blocks))?;
    put("summary.json", json::summary_json(runs))?;
    // A field job's plan with the gaps the implement left, for a map.
    for (i, r) in runs.iter().enumerate() {
        if let Some(doc) = field_geojson(r) {
            let name = if runs.len() == 1 {
                "field.geojson".to_string()
            } else {
                format!("field-{}.geojson", i + 1)
            };
            put(&name, format!("{doc:#}\n"))?;
        }
    }
    Ok(written)
}

/// The plan of a field job's run as GeoJSON with its coverage gaps (`kind = "gap"`).
fn field_geojson(r: &RunReport) -> Option<serde_json::Value> {
    let job = r.tracking.field_job.as_ref()?;
    let cfg = &r.run.config;
    let field = cfg.field.as_ref()?;
    let plan =
        furrow_control::route::ab::plan(field, &cfg.robot, cfg.reference.correction_margin).ok()?;
    let frame = furrow_control::geodesy::LocalFrame::new(
        cfg.gps.origin_lat_deg,
        cfg.gps.origin_lon_deg,
        cfg.gps.origin_alt_m,
    );
    let mut doc = furrow_control::route::export::geojson(&plan, &frame);
    furrow_control::route::export::add_gaps(&mut doc, &job.coverage.gaps, &frame);
    if let Some(h) = &job.headland {
        furrow_control::route::export::add_gap_polygons(&mut doc, &h.gaps, &frame);
    }
    Some(doc)
}
