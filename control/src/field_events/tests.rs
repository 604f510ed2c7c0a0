use super::*;
use crate::Scenario;

/// A straight 100 m row (open) or a 7 m circle (closed, length 14π), wet ground (slip 0.05,
/// side-slip gain 0.05), RTK σ 0.01 m and 0.05 s latency, and the given events.
fn scenario(closed: bool, events: &str) -> Result<Scenario, crate::Error> {
    let reference = if closed {
        "kind = \"circle\"\ntiming = \"time\"\nspeed_mps = 1.0\nradius_m = 7.0"
    } else {
        "kind = \"line\"\ntiming = \"path\"\nspeed_mps = 1.0\na_m = [0.0, 0.0]\nb_m = [100.0, 0.0]"
    };
    let text = format!(
        r#"
[robot]
name = "r"
track_width_m = 0.6
wheel_radius_m = 0.2
[sim]
duration_s = 100
control_period_s = 0.01
[controller]
kind = "smc"
[reference]
{reference}
[start]
x_m = 0.0
y_m = 0.0
theta_deg = 0
[plant]
ground = "wet"
[gps]
noise_sigma_m = 0.01
latency_s = 0.05
{events}
"#
    );
    Scenario::from_str(&text, "test.toml", std::path::Path::new("."), &[])
}

fn events(closed: bool, text: &str) -> FieldEvents {
    FieldEvents::of(&scenario(closed, text).unwrap())
}

fn error(text: &str) -> String {
    scenario(false, text).unwrap_err().to_string()
}

#[test]
fn base_is_the_scenario_and_applies_outside_every_event() {
    let ev = events(
        false,
        r#"
[[events]]
at_s = 30
duration_s = 20
gnss = "rtk_float"
[[events]]
from_m = 40
to_m = 55
slip_scale = 3.0
"#,
    );
    let b = ev.base();
    // [gps] and the wet preset of [plant] (PlantConfig::slip).
    assert_eq!(
        (
            b.quality,
            b.noise_sigma_m,
            b.gst_sigma_m,
            b.outage,
            b.latency_s
        ),
        (GnssQuality::RtkFixed, 0.01, 0.01, false, 0.05)
    );
    assert_eq!(
        (b.slip_left, b.slip_right, b.side_slip_gain_rad_per_mps2),
        (0.05, 0.05, 0.05)
    );
    assert_eq!(b.active, 0);
    // Outside [30, 50) s and [40, 55) m, on a grid that includes the windows' ends.
    for i in 0..=200 {
        let t = 0.5 * i as f64;
        for s in [-5.0, 0.0, 39.999, 55.0, 70.0, 120.0] {
            if !(30.0..50.0).contains(&t) {
                assert_eq!(ev.conditions(t, s), b, "t {t} s {s}");
            }
        }
    }
    assert_eq!(ev.conditions(50.0, 0.0), b, "the window is half-open");
    assert_eq!(ev.conditions(30.0, 0.0).active, 0b01);
    assert_eq!(ev.conditions(0.0, 40.0).active, 0b10);
    assert_eq!(ev.conditions(49.99, 54.99).active, 0b11);
}

#[test]
fn quality_sets_its_default_sigma_and_gst_follows_the_noise() {
    let ev = events(
        false,
        r#"
[[events]]
at_s = 10
duration_s = 5
gnss = "rtk_float"
[[events]]
at_s = 20
duration_s = 5
gnss = "dgps"
gst_sigma_m = 0
[[events]]
at_s = 30
duration_s = 5
gnss = "gps"
gnss_sigma_m = 3.0
latency_s = 0.2
[[events]]
at_s = 40
duration_s = 5
gnss = "rtk_fixed"
outage = true
"#,
    );
    let c = ev.conditions(12.0, 0.0);
    assert_eq!(
        (c.quality, c.noise_sigma_m, c.gst_sigma_m),
        (GnssQuality::RtkFloat, 0.1, 0.1)
    );
    let c = ev.conditions(22.0, 0.0);
    assert_eq!(
        (c.quality, c.noise_sigma_m, c.gst_sigma_m),
        (GnssQuality::Dgps, 0.5, 0.0)
    );
    let c = ev.conditions(32.0, 0.0);
    assert_eq!(
        (c.noise_sigma_m, c.gst_sigma_m, c.latency_s),
        (3.0, 3.0, 0.2)
    );
    // RTK fixed's default is the base σ; the slip is untouched by GNSS events.
    let c = ev.conditions(42.0, 0.0);
    assert_eq!((c.noise_sigma_m, c.outage, c.slip_left), (0.01, true, 0.05));
}

#[test]
fn a_time_event_without_duration_lasts_until_the_next_one_and_the_latest_start_wins() {
    let ev = events(
        false,
        r#"
[[events]]
at_s = 10
gnss = "rtk_float"
[[events]]
at_s = 30
latency_s = 0.3
duration_s = 10
[[events]]
at_s = 20
duration_s = 30
gnss = "dgps"
"#,
    );
    // Entry 0 runs [10, 20): entry 2 starts at 20 (entries need not be in time order).
    assert_eq!(ev.conditions(19.99, 0.0).active, 0b001);
    assert_eq!(ev.conditions(20.0, 0.0).active, 0b100);
    // [30, 40): entry 1 started after entry 2, so it alone is in effect — entry 2's dgps is not.
    let c = ev.conditions(35.0, 0.0);
    assert_eq!(
        (c.active, c.quality, c.latency_s),
        (0b010, GnssQuality::RtkFixed, 0.3)
    );
    // [40, 50): entry 2 again; after 50 nothing (entry 2 has an explicit duration).
    assert_eq!(ev.conditions(45.0, 0.0).quality, GnssQuality::Dgps);
    assert_eq!(ev.conditions(50.0, 0.0), ev.base());
    // The last time event without a duration never ends.
    let ev = events(false, "[[events]]\nat_s = 5\noutage = true\n");
    assert!(ev.conditions(1e9, 0.0).outage);
}

#[test]
fn range_events_override_the_time_event_and_later_entries_win_field_by_field() {
    let ev = events(
        false,
        r#"
[[events]]
from_m = 20
to_m = 60
slip_scale = 3.0
gnss = "dgps"
[[events]]
at_s = 0
slip_ratio_left = 0.4
side_slip_gain_rad_per_mps2 = 0.2
gnss = "rtk_float"
[[events]]
from_m = 40
to_m = 50
slip_ratio_left = 0.2
"#,
    );
    let c = ev.conditions(1.0, 10.0);
    assert_eq!(
        (c.slip_left, c.slip_right, c.quality),
        (0.4, 0.05, GnssQuality::RtkFloat)
    );
    // Range 0 over the time event: 3 × the base 0.05 on both wheels, dgps; the time event's
    // side-slip gain stays (range 0 does not set it).
    let c = ev.conditions(1.0, 30.0);
    assert!(
        (c.slip_left - 0.15).abs() < 1e-15 && (c.slip_right - 0.15).abs() < 1e-15,
        "{c:?}"
    );
    assert_eq!(
        (c.quality, c.side_slip_gain_rad_per_mps2, c.active),
        (GnssQuality::Dgps, 0.2, 0b011)
    );
    // Range 2 over range 0 on the left wheel only.
    let c = ev.conditions(1.0, 45.0);
    assert_eq!(c.slip_left, 0.2);
    assert!((c.slip_right - 0.15).abs() < 1e-15);
    assert_eq!(c.active, 0b111);
}

#[test]
fn ranges_repeat_every_lap_of_a_closed_path_and_may_span_its_start() {
    let ev = events(
        true,
        r#"
[[events]]
from_m = 40
to_m = 50
outage = true
"#,
    );
    let lap = 14.0 * std::f64::consts::PI; // 43.98 m
                                           // [40, lap) and [0, 50 − lap) on every lap, forwards and backwards.
    for n in -2..5 {
        let o = n as f64 * lap;
        assert!(ev.conditions(0.0, o + 41.0).outage, "lap {n}");
        assert!(
            ev.conditions(0.0, o + 1.0).outage,
            "lap {n}, past the start"
        );
        assert!(!ev.conditions(0.0, o + 50.0 - lap + 0.01).outage, "lap {n}");
        assert!(!ev.conditions(0.0, o + 39.99).outage, "lap {n}");
    }
    // On an open path the same range is taken as is.
    let ev = events(false, "[[events]]\nfrom_m = 40\nto_m = 50\noutage = true\n");
    assert!(ev.conditions(0.0, 45.0).outage);
    assert!(!ev.conditions(0.0, 45.0 + 100.0).outage);
}

#[test]
fn bad_events_name_the_field_the_range_and_the_fix() {
    assert_eq!(
        error("[[events]]\nat_s = 1\n[[events]]\nfrom_m = 5\nto_m = 3\n"),
        "test.toml: events[1].to_m must be > from_m = 5, got 3"
    );
    assert!(error("[[events]]\nat_s = 1\nfrom_m = 5\nto_m = 6\n")
        .contains("events[0] needs exactly one trigger: at_s (with an optional duration_s) or from_m and to_m, got both"));
    assert!(error("[[events]]\ngnss = \"dgps\"\n").contains("got neither"));
    assert!(
        error("[[events]]\nduration_s = 3\n").contains("events[0].duration_s needs events[0].at_s")
    );
    assert!(error("[[events]]\nfrom_m = 3\n").contains("events[0] needs both from_m and to_m"));
    assert_eq!(
        error("[[events]]\nat_s = -1\n"),
        "test.toml: events[0].at_s must be >= 0, got -1"
    );
    assert_eq!(
        error("[[events]]\nat_s = 1\nduration_s = 0\n"),
        "test.toml: events[0].duration_s must be > 0, got 0"
    );
    assert_eq!(
        error("[[events]]\nat_s = 1\nslip_ratio_right = 1.0\n"),
        "test.toml: events[0].slip_ratio_right must be in [0, 1), got 1"
    );
    assert!(
        error("[[events]]\nat_s = 1\nslip_scale = 2\nslip_ratio_left = 0.1\n")
            .contains("events[0] sets both slip_scale and slip_ratio_left/right: use one")
    );
    // Wet ground: 0.05 × 20 = 1 is not a slip ratio.
    assert_eq!(
        error("[[events]]\nat_s = 1\nslip_scale = 20\n"),
        "test.toml: events[0].slip_scale must be < 20 (the scaled slip ratio 0.05 × slip_scale must be < 1), got 20"
    );
    // 5 Hz: 1024 fixes in flight are 204.8 s.
    assert_eq!(
        error("[[events]]\nat_s = 1\nlatency_s = 300\n"),
        "test.toml: events[0].latency_s must be <= 204.8 (1024 fixes in flight at gps.rate_hz), got 300"
    );
    assert!(error("[[events]]\nat_s = 1\ngnss = \"float\"\n").contains("unknown variant `float`"));
    assert!(error("[[events]]\nat_s = 1\nsigma = 1\n").contains("unknown field `sigma`"));
    let many = "[[events]]\nat_s = 1\n".repeat(65);
    assert!(error(&many).contains("events: at most 64 entries, got 65"));
}

#[test]
fn events_round_trip_through_the_resolved_config_and_none_leave_it_unchanged() {
    let s = scenario(
        false,
        "[[events]]\nname = \"trees\"\nat_s = 3\ngnss = \"none\"\n",
    )
    .unwrap();
    let again =
        crate::config::from_str(&s.config.to_toml(), "r", std::path::Path::new("."), &[]).unwrap();
    assert_eq!(again, s.config);
    let plain = scenario(false, "").unwrap().config.to_toml();
    assert!(
        !plain.contains("events") && !plain.contains("gyro"),
        "{plain}"
    );
}
