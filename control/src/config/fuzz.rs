//! Fuzz campaign of the scenario loader: the TOML text and `--set` overrides, seeded from the
//! shipped configs, through [`Scenario::from_str`] as `furrow sim` and `furrow run` load them.
//! Ignored in CI; `docs/fuzz.sh` runs it.

use crate::fuzz::{self, Mutator};
use crate::Scenario;
use std::path::{Path, PathBuf};

const ORIGIN: &str = "fuzz.toml";

/// Overrides as users write them, attached to the seeds.
const OVERRIDES: &[&str] = &[
    "controller.k1=20",
    "controller.kind=smc",
    "controller.kind=pure_pursuit",
    "reference.timing=path",
    "reference.radius_m=3.5",
    "sim.duration_s=5",
    "sim.control_period_s=0.02",
    "metrics.settle_s=1",
    "gps.enabled=false",
    "estimator.kind=\"ekf\"",
    "plant.ground=wet",
    "start.theta_deg=-45",
    "hw.kind=serial",
    "runtime.pose_timeout_s=0.5",
];

const TOKENS: &[&[u8]] = &[
    b"kind",
    b"= ",
    b"[robot]",
    b"[[events]]",
    b"[hw]",
    b"true",
    b"false",
    b"1e999",
    b"0x10",
    b"\"\"\"",
    b"'''",
    b"inf",
    b"+nan",
    b"-1",
    b"1_000",
    b"1979-05-27T07:32:00Z",
    b"[]",
    b"{}",
    b"\0sim.duration_s=",
    b"\0reference.kind=polyline",
    b"\0controller.",
    b".k1=",
    b"file = \"paths/two-rows.csv\"",
    b"waypoints = [[0, 0], [1e300, 1]]",
];

fn configs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs")
}

/// Every shipped config, alone and with one or two overrides (after `\0`s).
fn seeds() -> Vec<Vec<u8>> {
    let mut texts: Vec<Vec<u8>> = std::fs::read_dir(configs_dir())
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    texts.sort();
    assert!(texts.len() >= 5, "shipped configs missing");
    let mut out = Vec::new();
    for (i, t) in texts.iter().enumerate() {
        out.push(t.clone());
        for (j, o) in OVERRIDES.iter().enumerate() {
            let mut s = t.clone();
            s.push(0);
            s.extend_from_slice(o.as_bytes());
            if (i + j) % 3 == 0 {
                s.push(0);
                s.extend_from_slice(OVERRIDES[(i * 7 + j) % OVERRIDES.len()].as_bytes());
            }
            out.push(s);
        }
    }
    out
}

/// Loads one input (`text\0override\0…`); asserts what must hold either way.
fn load(input: &[u8], base: &Path) -> bool {
    let mut parts = input.split(|&b| b == 0);
    let text = String::from_utf8_lossy(parts.next().unwrap_or_default());
    let overrides: Vec<String> = parts
        .map(|p| String::from_utf8_lossy(p).into_owned())
        .collect();
    match Scenario::from_str(&text, ORIGIN, base, &overrides) {
        Ok(s) => {
            assert!(s.config.steps() as f64 <= crate::config::MAX_STEPS + 1.0);
            // What is stored in the log must load to the same scenario.
            let again = crate::config::from_str(&s.config.to_toml(), ORIGIN, base, &[])
                .unwrap_or_else(|e| panic!("resolved config does not load: {e}"));
            assert_eq!(again, s.config, "resolved config does not round-trip");
            true
        }
        Err(e) => {
            let m = e.to_string();
            assert!(
                m.starts_with(ORIGIN) || m.starts_with("--set "),
                "error names neither the file nor the override: {m}"
            );
            false
        }
    }
}

#[test]
#[ignore = "fuzz campaign: docs/fuzz.sh"]
fn fuzz_campaign_config() {
    let wanted = fuzz::inputs_wanted();
    let base = configs_dir();
    let mut m = Mutator::new(0xC0F1_6000, seeds(), TOKENS, 4096);
    let r = fuzz::run("config (TOML + --set)", wanted, &mut m, |b| load(b, &base));
    fuzz::check(&r, wanted);
}
