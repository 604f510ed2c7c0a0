//! The measures of a field job (`reference.kind = "route"`): per pass and per turn, the
//! pass-to-pass error and the coverage, from the driven pose and the plan (re-planned from the
//! log's config, so the report needs nothing but the log).
//!
//! - Per pass: the cross-track error's statistics over the pass (bias = a steady offset).
//! - Per turn: how long it took, its largest |cross-track| and the share of its periods whose
//!   command the wheel limits saturated.
//! - Pass to pass, the agricultural measure of relative accuracy (as in ISO 12188-2's straight
//!   and level test): at stations every [`STATION_M`] along the passes, the driven spacing of
//!   adjacent passes minus the planned spacing, `(l_{i+1}(a) − l_i(a)) − (w − overlap)`, with
//!   `l_i(a)` pass `i`'s lateral position (from pass 0's line, towards the passes that follow)
//!   interpolated at `a`.
//! - Coverage: at each station the implement sweeps `[l_i(a) − w/2, l_i(a) + w/2]` of every
//!   pass driven there; against the worked area across the passes there (an A-B field's strip
//!   `[o_0 − w/2, o_{n−1} + w/2]`, a boundary field's cross-section inside its headland, split
//!   where an obstacle or a concave edge splits it) the union is covered, twice or more is
//!   overlapped, the rest is a gap. Lengths times the station spacing
//!   are areas. Written here as a one-dimensional sweep per station rather than polygon
//!   clipping: the passes are straight, so across each station the swept area is exactly a set
//!   of intervals, and the sweep needs no tolerance for near-degenerate polygons.
//! - Headland passes (around a boundary field's headland): per pass as the field's passes, and
//!   the headland band's coverage by polygon clipping instead (they turn at their corners):
//!   `route::headland::swept`, the implement's strip along the driven positions.

use super::align::Aligned;
use super::error_stats::ErrorStats;
use furrow_control::config::{Config, ReferenceKind};
use furrow_control::route::{ab, polygon, SegmentKind};
use serde::Serialize;

/// How far past a pivot that ends a turn the samples still count in the turn (m): more than
/// the robot's offset from the pivot while it turns there (the tracking error, about 1 cm).
const PIVOT_SLACK_M: f64 = 0.03;

/// Spacing of the stations along the passes (m).
pub const STATION_M: f64 = 0.1;

/// Most (pass, station) cells the coverage keeps: 10 M, 160 MB.
const MAX_CELLS: usize = 10_000_000;

/// A pass's samples farther apart than this along the passes leave the stations between them
/// undriven (a 100 Hz log at field speeds has them centimetres apart; a metre is a hole).
const MAX_SAMPLE_GAP_M: f64 = 1.0;

/// One pass.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PassStats {
    /// Pass number across the field (0 = the A-B line's, or a boundary field's first).
    pub index: usize,
    pub t_start_s: f64,
    pub t_end_s: f64,
    /// Signed cross-track error (m), positive left of the driving direction.
    pub cross_track_m: ErrorStats,
}

/// One headland turn, or one bypass of an obstacle (`shape` = "bypass").
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TurnStats {
    /// The pass it leaves (a bypass: the pass it lies in), a headland pass if `after` says so.
    pub after_pass: usize,
    /// What it leaves: "pass" or "headland_pass".
    pub after: &'static str,
    pub shape: &'static str,
    pub duration_s: f64,
    /// Largest |cross-track| in the turn (m).
    pub max_deviation_m: f64,
    /// Share of the turn's periods with a saturated command.
    pub saturated_fraction: f64,
}

/// What the implement covered of the worked area.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Coverage {
    /// The worked area (inside the headland), m².
    pub field_m2: f64,
    /// Covered at least once, % of the field.
    pub covered_pct: f64,
    /// Covered twice or more, % of the field.
    pub overlapped_pct: f64,
    /// What the plan overlaps, % of the field.
    pub planned_overlap_pct: f64,
    /// Not covered, m².
    pub gap_m2: f64,
    /// The gaps as closed rings in the local frame (m), counter-clockwise or not.
    pub gaps: Vec<Vec<[f64; 2]>>,
}

/// What the headland passes covered of the headland band.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HeadlandCoverage {
    /// The band (the field less its worked area), m².
    pub band_m2: f64,
    /// Covered at least once, % of the band.
    pub covered_pct: f64,
    /// Not covered, m².
    pub gap_m2: f64,
    /// The gaps in the local frame (m): each its exterior ring and its holes.
    pub gaps: Vec<Vec<Vec<[f64; 2]>>>,
}

/// The measures of a field job.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldJob {
    pub passes: Vec<PassStats>,
    /// Passes around the headland, numbered from the boundary (none unless planned).
    pub headland_passes: Vec<PassStats>,
    pub turns: Vec<TurnStats>,
    /// Driven minus planned spacing of adjacent passes at every station both drove (m).
    pub pass_to_pass_m: ErrorStats,
    pub coverage: Coverage,
    /// With headland passes: their coverage of the headland.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub headland: Option<HeadlandCoverage>,
}

/// The field job of `a` (statistics of passes and turns after `settle_s`; pass-to-pass and
/// coverage over the whole run), or `None` if the run did not drive a planned field.
pub fn of(a: &Aligned, cfg: &Config, settle_s: f64) -> Option<FieldJob> {
    let field = cfg.field.as_ref()?;
    if cfg.reference.kind != ReferenceKind::Route {
        return None;
    }

    let plan = ab::plan(field, &cfg.robot, cfg.reference.correction_margin).ok()?;
    let segments = plan.route.segments();
    // A robot turning on a pivot that ends a turn projects up to its offset from the pivot
    // past it: those few centimetres count in the turn, not in the next pass.
    let seg_of = |s: f64| plan.route.segment_index_at(s, PIVOT_SLACK_M);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); segments.len()];
    for i in 0..a.len() {
        members[seg_of(a.path_s[i])].push(i);
    }
    let mut passes = Vec::new();
    let mut headland_passes = Vec::new();
    let mut turns = Vec::new();
    let mut tracks = Vec::new();
    let mut after = "pass";
    for (g, idx) in segments.iter().zip(&members) {
        if g.kind == SegmentKind::Headland {
            tracks.push(idx.iter().map(|&i| [a.x[i], a.y[i]]).collect::<Vec<_>>());
        }
        let leaves = after;
        after = match g.kind {
            SegmentKind::Headland => "headland_pass",
            SegmentKind::Pass => "pass",
            _ => after,
        };
        let settled: Vec<usize> = idx
            .iter()
            .copied()
            .filter(|&i| a.t[i] >= settle_s)
            .collect();
        if settled.is_empty() {
            continue;
        }
        let (t0, t1) = (a.t[settled[0]], a.t[settled[settled.len() - 1]]);
        let e: Vec<f64> = settled.iter().map(|&i| a.cross_track[i]).collect();
        match g.kind {
            SegmentKind::Pass | SegmentKind::Headland => {
                let stats = PassStats {
                    index: g.index,
                    t_start_s: t0,
                    t_end_s: t1,
                    cross_track_m: ErrorStats::of(&e),
                };
                if g.kind == SegmentKind::Pass {
                    passes.push(stats)
                } else {
                    headland_passes.push(stats)
                }
            }
            // A bypass (around an obstacle, within its pass) is measured like a turn.
            SegmentKind::Turn(_) | SegmentKind::Bypass => turns.push(TurnStats {
                after_pass: g.index,
                after: leaves,
                shape: match g.kind {
                    SegmentKind::Turn(shape) => shape.name(),
                    _ => "bypass",
                },
                duration_s: t1 - t0,
                max_deviation_m: e.iter().fold(0.0, |m: f64, x| m.max(x.abs())),
                saturated_fraction: settled.iter().filter(|&&i| a.saturated[i]).count() as f64
                    / settled.len() as f64,
            }),
        }
    }
    // The A-B frame: along from A towards B, lateral towards the field's side.
    // The field's frame: along the passes from where the field begins, across them from
    // pass 0's line.
    let frame = FieldFrame {
        a: plan.origin,
        u: [plan.heading.cos(), plan.heading.sin()],
        n: plan.lateral,
        len: plan.along,
    };
    let driven = segments
        .iter()
        .zip(&members)
        .filter(|(g, idx)| g.kind == SegmentKind::Pass && !idx.is_empty())
        .count();
    // Stations every STATION_M, fewer on a field so large that passes × stations would pass
    // MAX_CELLS (memory is bounded whatever the config says).
    let n_st = ((frame.len / STATION_M).ceil() as usize).clamp(1, MAX_CELLS / driven.max(1));
    let step = frame.len / n_st as f64;
    let stations: Vec<f64> = (0..n_st).map(|k| (k as f64 + 0.5) * step).collect();
    // Each pass's lateral position at each station it drove over, passes side by side (in
    // the field's order, whatever the driving order).
    let mut lateral: Vec<(usize, Vec<Option<f64>>)> = segments
        .iter()
        .zip(&members)
        .filter(|(g, idx)| g.kind == SegmentKind::Pass && !idx.is_empty())
        .map(|(g, idx)| {
            let mut pts: Vec<(f64, f64)> =
                idx.iter().map(|&i| frame.local(a.x[i], a.y[i])).collect();
            pts.sort_by(|p, q| p.0.total_cmp(&q.0));
            let at = stations.iter().map(|&s| interpolate(&pts, s)).collect();
            (g.index, at)
        })
        .collect();
    lateral.sort_by_key(|l| l.0);
    // A pass split by an obstacle is driven in stretches: one pass, its stretches merged.
    lateral.dedup_by(|later, first| {
        let same = later.0 == first.0;
        if same {
            for (f, l) in first.1.iter_mut().zip(&later.1) {
                *f = f.or(*l);
            }
        }
        same
    });
    let mut p2p = Vec::new();
    // Neighbours only: a pass not driven leaves its two sides unpaired.
    for w in lateral.windows(2).filter(|w| w[1].0 == w[0].0 + 1) {
        for (l0, l1) in w[0].1.iter().zip(&w[1].1) {
            if let (Some(l0), Some(l1)) = (l0, l1) {
                p2p.push(l1 - l0 - plan.spacing);
            }
        }
    }
    let width = field.implement_width_m;
    let strips = polygon::cross_sections(&plan, &stations);
    let mut sweep = Sweep::default();
    for (k, &s) in stations.iter().enumerate() {
        let mut swept: Vec<(f64, f64)> = lateral
            .iter()
            .filter_map(|l| l.1[k])
            .map(|l| (l - 0.5 * width, l + 0.5 * width))
            .collect();
        swept.sort_by(|p, q| p.0.total_cmp(&q.0));
        sweep.station(s, step, &strips[k], &swept);
    }
    // The worked area as the stations see it (exact for an A-B field's rectangle).
    let field_m2 = strips
        .iter()
        .flatten()
        .map(|(lo, hi)| (hi - lo) * step)
        .sum::<f64>();
    let pct = |m2: f64| 100.0 * m2 / field_m2;
    // Adjacent planned passes overlap by `overlap_m` over the shorter one's length.
    let lengths = plan_pass_lengths(&plan);
    let planned = lengths
        .windows(2)
        .filter(|w| w[1].0 == w[0].0 + 1)
        .map(|w| w[0].1.min(w[1].1) * field.overlap_m)
        .sum::<f64>();
    let (covered, overlapped, gap_m2) = (sweep.covered, sweep.overlapped, sweep.gap);
    let gaps = sweep
        .finish(step)
        .into_iter()
        .map(|ring| ring.into_iter().map(|(s, l)| frame.world(s, l)).collect())
        .collect();
    let headland = (!tracks.is_empty()).then(|| {
        let h = furrow_control::route::headland::swept(&plan, field.headland_m, width, &tracks);
        HeadlandCoverage {
            band_m2: h.band_m2,
            covered_pct: 100.0 * h.covered_m2 / h.band_m2,
            gap_m2: h.band_m2 - h.covered_m2,
            gaps: h.gaps,
        }
    });
    Some(FieldJob {
        passes,
        headland_passes,
        turns,
        headland,
        pass_to_pass_m: ErrorStats::of(&p2p),
        coverage: Coverage {
            field_m2,
            covered_pct: pct(covered),
            overlapped_pct: pct(overlapped),
            planned_overlap_pct: pct(planned),
            gap_m2,
            gaps,
        },
    })
}

/// Each planned pass's number and length (m; a pass split by obstacles summed), by number.
fn plan_pass_lengths(plan: &ab::FieldPlan) -> Vec<(usize, f64)> {
    let mut by: std::collections::BTreeMap<usize, f64> = Default::default();
    for g in plan.route.segments() {
        if g.kind == SegmentKind::Pass {
            *by.entry(g.index).or_default() += g.s_end - g.s_start;
        }
    }
    by.into_iter().collect()
}

/// Coordinates along a field's passes and across them.
struct FieldFrame {
    a: [f64; 2],
    u: [f64; 2],
    n: [f64; 2],
    len: f64,
}

impl FieldFrame {
    /// (along, lateral) of a point.
    fn local(&self, x: f64, y: f64) -> (f64, f64) {
        let (dx, dy) = (x - self.a[0], y - self.a[1]);
        (
            dx * self.u[0] + dy * self.u[1],
            dx * self.n[0] + dy * self.n[1],
        )
    }

    /// The point at (along, lateral).
    fn world(&self, s: f64, l: f64) -> [f64; 2] {
        [
            self.a[0] + s * self.u[0] + l * self.n[0],
            self.a[1] + s * self.u[1] + l * self.n[1],
        ]
    }
}

/// Lateral position at `s` of points sorted by `s`, linear between neighbours; `None` outside
/// them or across a hole of more than [`MAX_SAMPLE_GAP_M`] (the pass was not driven there).
fn interpolate(pts: &[(f64, f64)], s: f64) -> Option<f64> {
    let j = pts.partition_point(|p| p.0 < s);
    if j == 0 || j == pts.len() {
        return None;
    }
    let (p, q) = (pts[j - 1], pts[j]);
    if q.0 - p.0 > MAX_SAMPLE_GAP_M {
        return None;
    }
    let f = if q.0 > p.0 {
        (s - p.0) / (q.0 - p.0)
    } else {
        0.0
    };
    Some(p.1 + f * (q.1 - p.1))
}

/// Station-by-station union of swept intervals against the strip, and the gaps joined across
/// stations into polygons.
#[derive(Default)]
struct Sweep {
    covered: f64,
    overlapped: f64,
    gap: f64,
    /// Gaps still growing: per gap, its (station, low, high) slices.
    open: Vec<Vec<(f64, f64, f64)>>,
    closed: Vec<Vec<(f64, f64, f64)>>,
}

impl Sweep {
    /// One station at `s`, `step` wide: the worked area there is `strips` (disjoint, lowest
    /// first: more than one where an obstacle or a concave edge splits it), `swept` sorted by
    /// their low ends.
    fn station(&mut self, s: f64, step: f64, strips: &[(f64, f64)], swept: &[(f64, f64)]) {
        let mut gaps = Vec::new();
        for &strip in strips {
            let clip = |(lo, hi): (f64, f64)| (lo.max(strip.0), hi.min(strip.1));
            let mut reach = strip.0; // covered up to here
            let mut second = strip.0; // covered twice up to here
            for &iv in swept {
                let (lo, hi) = clip(iv);
                if hi <= lo {
                    continue;
                }
                // Twice covered: this interval against what the earlier ones reach.
                let twice = (hi.min(reach) - lo.max(second)).max(0.0);
                self.overlapped += twice * step;
                second = second.max(hi.min(reach));
                if lo > reach {
                    gaps.push((reach, lo));
                }
                self.covered += (hi - lo.max(reach)).max(0.0) * step;
                reach = reach.max(hi);
            }
            if reach < strip.1 {
                gaps.push((reach, strip.1));
            }
        }
        self.gap += gaps.iter().map(|g| g.1 - g.0).sum::<f64>() * step;
        // Join each gap to an open one it overlaps at the previous station.
        let mut next = Vec::new();
        let mut open = std::mem::take(&mut self.open);
        for (lo, hi) in gaps {
            let found = open.iter().position(|g| {
                let &(_, plo, phi) = g.last().unwrap_or(&(0.0, 0.0, 0.0));
                plo < hi && lo < phi
            });
            let mut g = found.map(|i| open.swap_remove(i)).unwrap_or_default();
            g.push((s, lo, hi));
            next.push(g);
        }
        self.closed.extend(open);
        self.open = next;
    }

    /// The gaps as rings of (along, lateral): the low edge forward, the high edge back, each
    /// slice spanning its station (`step` wide).
    fn finish(mut self, step: f64) -> Vec<Vec<(f64, f64)>> {
        self.closed.append(&mut self.open);
        self.closed
            .into_iter()
            .map(|g| {
                let half = 0.5 * step;
                let mut ring: Vec<(f64, f64)> = Vec::new();
                for &(s, lo, _) in &g {
                    ring.push((s - half, lo));
                    ring.push((s + half, lo));
                }
                for &(s, _, hi) in g.iter().rev() {
                    ring.push((s + half, hi));
                    ring.push((s - half, hi));
                }
                ring.push(ring[0]);
                ring
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two 1 m passes planned 1 m apart in a 2 m strip, driven 5 cm apart too far: a 5 cm gap
    /// between them; 3 cm too close: 3 cm twice covered.
    #[test]
    fn the_sweep_finds_the_gap_and_the_overlap_of_two_passes() {
        let strip = (-0.5, 1.5);
        let mut w = Sweep::default();
        for k in 0..10 {
            w.station(k as f64 + 0.5, 1.0, &[strip], &[(-0.5, 0.5), (0.55, 1.55)]);
        }
        assert!((w.gap - 10.0 * 0.05).abs() < 1e-12, "{}", w.gap);
        assert!((w.covered - 10.0 * 1.95).abs() < 1e-12, "{}", w.covered);
        assert_eq!(w.overlapped, 0.0);
        let rings = w.finish(1.0);
        assert_eq!(rings.len(), 1, "one gap along the whole strip");
        let area = 0.5
            * rings[0]
                .windows(2)
                .map(|p| p[0].0 * p[1].1 - p[1].0 * p[0].1)
                .sum::<f64>();
        assert!((area.abs() - 0.5).abs() < 1e-9, "{area}");
        let mut w = Sweep::default();
        w.station(0.5, 1.0, &[strip], &[(-0.5, 0.5), (0.47, 1.47), (1.4, 1.6)]);
        // Twice: [0.47, 0.5] and [1.4, 1.47]; a gap: none; covered [−0.5, 1.5].
        assert!((w.overlapped - 0.1).abs() < 1e-12, "{}", w.overlapped);
        assert!((w.covered - 2.0).abs() < 1e-12);
        assert_eq!(w.gap, 0.0);
    }

    #[test]
    fn interpolation_leaves_out_what_was_not_driven() {
        let pts = [(0.0, 1.0), (0.5, 2.0), (3.0, 0.0)];
        assert_eq!(interpolate(&pts, 0.25), Some(1.5));
        assert_eq!(interpolate(&pts, 1.0), None, "a 2.5 m hole");
        assert_eq!(interpolate(&pts, -0.1), None);
    }
}
