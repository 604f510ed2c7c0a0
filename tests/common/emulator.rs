//! `furrow emulate` driven from a test: an RTK receiver and an ODrive on pseudo-terminals.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// `furrow emulate` in the background, killed (SIGTERM: it writes its truth) at the end.
pub struct Emulator {
    child: Child,
    /// The GPS and motor ports (symlinks to ptys).
    pub gps: String,
    pub motor: String,
    truth: PathBuf,
}

impl Emulator {
    pub fn start(config: &str, dir: &Path, extra: &[&str]) -> Emulator {
        let truth = dir.join("truth.csv");
        let mut child = Command::new(env!("CARGO_BIN_EXE_furrow"))
            .current_dir(super::root())
            .args(["emulate", config, "--dir"])
            .arg(dir.join("dev"))
            .arg("--truth")
            .arg(&truth)
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let mut path = |want: &str| {
            let l = lines.next().expect("emulator output").unwrap();
            let (k, p) = l.split_once(' ').unwrap();
            assert_eq!(k, want, "{l}");
            p.to_string()
        };
        let (gps, motor) = (path("gps"), path("motor"));
        Emulator {
            child,
            gps,
            motor,
            truth,
        }
    }

    /// The `--set`s that point a run's hw-io at this emulator's devices.
    pub fn hw_sets(&self) -> [String; 3] {
        [
            "hw.kind=serial".to_string(),
            format!("hw.gps.port={}", self.gps),
            format!("hw.motor.port={}", self.motor),
        ]
    }

    /// Stops it; its summary line (stderr) and the truth rows (unix s, x, y).
    pub fn finish(self) -> (String, Vec<(f64, f64, f64)>) {
        // SAFETY: kill(2) on our own child.
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        let o = self.child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(o.status.success(), "emulator: {err}");
        let rows = std::fs::read_to_string(&self.truth)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
                (v[1], v[2], v[3])
            })
            .collect();
        (err, rows)
    }
}
