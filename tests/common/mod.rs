//! Helpers shared by the end-to-end tests of the `furrow` binary.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (configs live there).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh, empty directory for one test under cargo's per-target temporary directory.
pub fn fresh_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `furrow` with `args` from the repository root.
pub fn furrow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_furrow"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run furrow")
}

/// Runs `furrow sim CONFIG --out DIR --quiet [--set ...]`, asserts success and returns the
/// parsed summary.
pub fn sim(config: &str, out: &Path, sets: &[&str]) -> serde_json::Value {
    let mut args = vec!["sim", config, "--out", out.to_str().unwrap(), "--quiet"];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let o = furrow(&args);
    assert!(
        o.status.success(),
        "furrow {args:?} failed: {}\n{}",
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&o.stdout)
    );
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// A number from the summary by JSON pointer, e.g. "/cross_track_error_m/p95".
pub fn num(v: &serde_json::Value, pointer: &str) -> f64 {
    v.pointer(pointer)
        .and_then(|x| x.as_f64())
        .unwrap_or_else(|| panic!("{pointer} missing in {v}"))
}

/// A Python interpreter with the third-party `mcap` reader and its protobuf support: a virtual
/// environment under cargo's temporary directory, created and filled from
/// `tests/support/requirements.txt` on first use, so `cargo test` needs nothing installed but
/// `python3` (with `venv`) and access to PyPI.
pub fn python_with_mcap() -> PathBuf {
    let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("py-mcap");
    let py = venv.join("bin/python3");
    let ready = |py: &Path| {
        Command::new(py)
            .args(["-c", "import mcap, mcap_protobuf"])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false)
    };
    if ready(&py) {
        return py;
    }
    let run = |cmd: &mut Command, what: &str| {
        let o = cmd.output().unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(
            o.status.success(),
            "{what} failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    run(
        Command::new("python3").args(["-m", "venv"]).arg(&venv),
        "python3 -m venv",
    );
    let req = root().join("tests/support/requirements.txt");
    run(
        Command::new(&py)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "-r",
            ])
            .arg(&req),
        "pip install -r tests/support/requirements.txt",
    );
    assert!(ready(&py), "mcap still not importable after installing it");
    py
}
