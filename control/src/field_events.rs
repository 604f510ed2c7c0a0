//! The field conditions in effect at a time and place: the scenario's base (`[gps]`,
//! `[plant]`), overridden by the active time-triggered event of `[[events]]`, then by every
//! active arc-length event in entry order (later entries win, field by field).
//!
//! One evaluation for everyone: the simulator applies it to the receiver and the plant, and the
//! recorder logs it, both from the same true pose, so the log says what the plant did.
//!
//! - The active time event at `t` is, among the time events whose window `[at_s, end)`
//!   contains `t`, the one that started last (ties: the later entry); an event without
//!   `duration_s` ends where the next time event (by `at_s`) starts, or never.
//! - An arc-length event is active while `from_m ≤ s < to_m`, with `s` the projection of the
//!   true pose on the reference path; on a closed path of length `L` the range repeats every
//!   lap: active iff `from_m + (s − from_m) mod L < to_m`.
//! - Setting `gnss` sets the quality and the noise σ (`gnss_sigma_m`, else the quality's
//!   default, [`GnssQuality::default_sigma_m`]); setting a noise σ sets the reported GST σ
//!   too unless `gst_sigma_m` is given. `slip_scale` multiplies `[plant]`'s ratios (not the
//!   side-slip gain).
//!
//! [`FieldEvents::conditions`] is pure and allocation-free (the events are resolved once in
//! [`FieldEvents::new`]).

use crate::config::{Config, GnssQuality, Trigger};
use crate::reference::Path;

/// What the field is like at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldConditions {
    /// Fix quality the receiver reports.
    pub quality: GnssQuality,
    /// Position noise σ per axis (m).
    pub noise_sigma_m: f64,
    /// σ the receiver states (GST, `GpsFixMsg::sigma_m`); 0: no GST.
    pub gst_sigma_m: f64,
    /// The receiver is silent.
    pub outage: bool,
    /// Receiver latency (s).
    pub latency_s: f64,
    /// Longitudinal slip ratio of each wheel.
    pub slip_left: f64,
    pub slip_right: f64,
    /// Side-slip gain (rad per m/s²).
    pub side_slip_gain_rad_per_mps2: f64,
    /// Bit `i` set: entry `i` of `[[events]]` is active.
    pub active: u64,
}

/// What one event changes; `None` leaves the field as it is.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Override {
    quality: Option<GnssQuality>,
    noise_sigma_m: Option<f64>,
    gst_sigma_m: Option<f64>,
    outage: Option<bool>,
    latency_s: Option<f64>,
    slip_left: Option<f64>,
    slip_right: Option<f64>,
    side_slip_gain: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Window {
    /// `[start, end)` in s.
    Time { start: f64, end: f64 },
    /// `[from, to)` in m of arc length.
    Range { from: f64, to: f64 },
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Event {
    window: Window,
    set: Override,
}

/// The scenario's events, resolved.
///
/// ```
/// use furrow_control::{field_events::FieldEvents, Scenario};
/// let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
/// let s = Scenario::load(&root.join("configs/field-float.toml"), &[]).unwrap();
/// let ev = FieldEvents::of(&s);
/// let c = ev.conditions(35.0, 0.0);
/// assert_eq!((c.quality.code(), c.noise_sigma_m, c.active), (5, 0.1, 1));
/// assert_eq!(ev.conditions(10.0, 0.0), ev.base());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FieldEvents {
    base: FieldConditions,
    events: Vec<Event>,
    /// Length of a closed path (ranges repeat every lap); `None` for an open path.
    lap_m: Option<f64>,
    any_range: bool,
}

impl FieldEvents {
    /// The events of a validated `cfg` on `path` (the reference path, for arc-length triggers).
    pub fn new(cfg: &Config, path: &dyn Path) -> Self {
        let (sl, sr, g) = cfg.plant.slip();
        let fixed = cfg.gps.noise_sigma_m;
        let base = FieldConditions {
            quality: GnssQuality::RtkFixed,
            noise_sigma_m: fixed,
            gst_sigma_m: fixed,
            outage: false,
            latency_s: cfg.gps.latency_s,
            slip_left: sl,
            slip_right: sr,
            side_slip_gain_rad_per_mps2: g,
            active: 0,
        };
        let starts: Vec<f64> = cfg.events.iter().filter_map(|e| e.at_s).collect();
        let events = cfg
            .events
            .iter()
            .map(|e| {
                let window = match e.trigger() {
                    Trigger::Time { at_s, duration_s } => Window::Time {
                        start: at_s,
                        end: match duration_s {
                            Some(d) => at_s + d,
                            None => starts
                                .iter()
                                .copied()
                                .filter(|&s| s > at_s)
                                .fold(f64::INFINITY, f64::min),
                        },
                    },
                    Trigger::Range { from_m, to_m } => Window::Range {
                        from: from_m,
                        to: to_m,
                    },
                };
                let noise = e.gnss_sigma_m.or(e.gnss.map(|q| q.default_sigma_m(fixed)));
                let set = Override {
                    quality: e.gnss,
                    noise_sigma_m: noise,
                    gst_sigma_m: e.gst_sigma_m.or(noise),
                    outage: e.outage,
                    latency_s: e.latency_s,
                    slip_left: e.slip_ratio_left.or(e.slip_scale.map(|k| k * sl)),
                    slip_right: e.slip_ratio_right.or(e.slip_scale.map(|k| k * sr)),
                    side_slip_gain: e.side_slip_gain_rad_per_mps2,
                };
                Event { window, set }
            })
            .collect::<Vec<_>>();
        let len = path.length();
        FieldEvents {
            base,
            any_range: events
                .iter()
                .any(|e| matches!(e.window, Window::Range { .. })),
            events,
            lap_m: (path.is_closed() && len > 0.0).then_some(len),
        }
    }

    /// The events of a scenario, on its path.
    pub fn of(s: &crate::Scenario) -> Self {
        Self::new(&s.config, s.path.as_ref())
    }

    /// No events: the conditions are always the base.
    pub fn is_empty(&self) -> bool {
        self.events.is_empty()
    }

    /// Number of events.
    pub fn len(&self) -> usize {
        self.events.len()
    }

    /// Whether any event is triggered by arc length (the caller must then track the true
    /// pose's projection on the path).
    pub fn needs_path(&self) -> bool {
        self.any_range
    }

    /// The conditions outside every event.
    pub fn base(&self) -> FieldConditions {
        self.base
    }

    /// The conditions at time `t_s` (s since the start) with the true pose's projection at
    /// arc length `path_s` (m; ignored unless [`needs_path`](Self::needs_path)).
    pub fn conditions(&self, t_s: f64, path_s: f64) -> FieldConditions {
        let mut c = self.base;
        // The time event that started last among those active.
        let mut time: Option<(usize, f64)> = None;
        for (i, e) in self.events.iter().enumerate() {
            if let Window::Time { start, end } = e.window {
                if t_s >= start && t_s < end && time.is_none_or(|(_, s)| start >= s) {
                    time = Some((i, start));
                }
            }
        }
        if let Some((i, _)) = time {
            apply(&mut c, &self.events[i].set);
            c.active |= 1 << i;
        }
        for (i, e) in self.events.iter().enumerate() {
            if let Window::Range { from, to } = e.window {
                if self.in_range(path_s, from, to) {
                    apply(&mut c, &e.set);
                    c.active |= 1 << i;
                }
            }
        }
        c
    }

    fn in_range(&self, s: f64, from: f64, to: f64) -> bool {
        match self.lap_m {
            Some(l) => from + (s - from).rem_euclid(l) < to,
            None => s >= from && s < to,
        }
    }
}

fn apply(c: &mut FieldConditions, o: &Override) {
    let set = |dst: &mut f64, v: Option<f64>| {
        if let Some(v) = v {
            *dst = v;
        }
    };
    if let Some(q) = o.quality {
        c.quality = q;
    }
    set(&mut c.noise_sigma_m, o.noise_sigma_m);
    set(&mut c.gst_sigma_m, o.gst_sigma_m);
    if let Some(b) = o.outage {
        c.outage = b;
    }
    set(&mut c.latency_s, o.latency_s);
    set(&mut c.slip_left, o.slip_left);
    set(&mut c.slip_right, o.slip_right);
    set(&mut c.side_slip_gain_rad_per_mps2, o.side_slip_gain);
}

/// The true pose's arc length on the path, followed period by period with the previous
/// projection as the hint (as the recorder's summary does), so every user gets the same `s`.
#[derive(Debug, Clone, Copy, Default)]
pub struct PathProgress {
    s: Option<f64>,
}

impl PathProgress {
    /// The projection of `(x, y)`; call once per period.
    pub fn update(&mut self, path: &dyn Path, x: f64, y: f64) -> f64 {
        let s = path.project(x, y, self.s);
        self.s = Some(s);
        s
    }
}

#[cfg(test)]
mod tests;
