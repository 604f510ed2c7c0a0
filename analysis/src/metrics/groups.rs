//! Error statistics per lap of a closed path and per segment of a polyline.

use super::align::Aligned;
use super::ErrorSet;
use serde::Serialize;

/// The errors of one lap or segment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Group {
    /// Lap number (`⌊s/L⌋`, from 0) or segment number (waypoint `i` to `i + 1`, from 0).
    pub index: i64,
    /// First and last sample time in the group (s).
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub errors: ErrorSet,
}

fn grouped(a: &Aligned, idx: &[usize], key: impl Fn(usize) -> i64) -> Vec<Group> {
    let mut keys: Vec<(i64, usize)> = idx.iter().map(|&i| (key(i), i)).collect();
    keys.sort();
    let mut out = Vec::new();
    let mut start = 0;
    while start < keys.len() {
        let k = keys[start].0;
        let end = keys[start..]
            .iter()
            .position(|&(kk, _)| kk != k)
            .map_or(keys.len(), |p| start + p);
        let members: Vec<usize> = keys[start..end].iter().map(|&(_, i)| i).collect();
        out.push(Group {
            index: k,
            t_start_s: a.t[members[0]],
            t_end_s: a.t[members[members.len() - 1]],
            errors: ErrorSet::of(a, &members),
        });
        start = end;
    }
    out
}

/// Per lap: lap `⌊s/L⌋` of the tracked projection `s`.
pub fn by_lap(a: &Aligned, idx: &[usize], length: f64) -> Vec<Group> {
    if !(length > 0.0) {
        return Vec::new();
    }
    grouped(a, idx, |i| (a.path_s[i] / length).floor() as i64)
}

/// Per segment: the segment `i` with `starts[i] ≤ s < starts[i + 1]` (the first and last
/// segments also take what lies before and beyond the path). On a closed path (`period` its
/// length, `starts` ending with it) `s` is taken modulo the length, so every lap adds to the
/// same segments. Empty without at least two waypoints.
pub fn by_segment(a: &Aligned, idx: &[usize], starts: &[f64], period: Option<f64>) -> Vec<Group> {
    if starts.len() < 2 {
        return Vec::new();
    }
    let last = starts.len() as i64 - 2;
    grouped(a, idx, |i| {
        let s = match period {
            Some(l) if l > 0.0 => a.path_s[i].rem_euclid(l),
            _ => a.path_s[i],
        };
        let k = starts.partition_point(|&b| b <= s) as i64 - 1;
        k.clamp(0, last)
    })
}
