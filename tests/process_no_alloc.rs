//! The process loops themselves, not a copy: a real-time run of the stack, each process the
//! `furrow` binary with its recycling allocator, reporting on `/status` the heap allocations of
//! its whole process (every thread) since start-up ended (`WARM_UP_PERIODS`, 100 periods).
//! What reaches the system allocator must be none; what the recycling allocator serves is
//! iceoryx2's one `Rc` per published sample, so at least one per period for a process that
//! publishes every period. The logger, which compresses and writes, is not a control loop and
//! is not held to it. `tests/loop_no_alloc.rs` pins the per-iteration figures in one thread.

mod common;
use common::{assert_no_shm, decode_flat, fresh_dir, mcap_messages, u};
use std::process::{Command, Stdio};

#[test]
fn the_control_processes_never_reach_the_system_heap_after_start_up() {
    no_system_heap("process_no_alloc", &[]);
}

/// Composed, the three nodes' loop is one process's: its counts (reported by each node) are
/// the whole process's.
#[test]
fn the_composed_process_never_reaches_the_system_heap_after_start_up() {
    no_system_heap(
        "process_no_alloc_composed",
        &[
            "--set",
            r#"runtime.compose=["estimator","reference","controller"]"#,
        ],
    );
}

/// One real-time stack at a time on a 2-core machine.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn no_system_heap(name: &str, extra: &[&str]) {
    let _one_at_a_time = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let out = fresh_dir(name);
    let prefix = format!("furrow_test_{name}_{}_", std::process::id());
    let o = Command::new(env!("CARGO_BIN_EXE_furrow"))
        .current_dir(common::root())
        .args([
            "run",
            "configs/field-circle-7m.toml",
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--prefix", &prefix, "--quiet", "--clock", "realtime"])
        .args(["--set", "sim.duration_s=8", "--set", "metrics.settle_s=0"])
        .args([
            "--set",
            "estimator.kind=ekf",
            "--set",
            "controller.kind=smc",
        ])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // StatusMsg fields: 4 process, 6 periods, 12 heap_recycled, 13 heap_system.
    let status: Vec<_> = mcap_messages(&out.join("run.mcap"))["/status"]
        .iter()
        .map(|(_, _, d)| decode_flat(d))
        .collect();
    use furrow_control::msg::Process;
    for p in [
        Process::HwIo,
        Process::Estimator,
        Process::Reference,
        Process::Controller,
    ] {
        let last = status
            .iter()
            .filter(|m| u(m, 4) == p as u64)
            .max_by_key(|m| u(m, 6))
            .unwrap_or_else(|| panic!("{} reported", p.name()));
        let (periods, recycled, system) = (u(last, 6), u(last, 12), u(last, 13));
        eprintln!(
            "{}: {periods} periods; after start-up {recycled} allocations recycled, {system} reached the system heap",
            p.name()
        );
        assert!(periods >= 700, "{} did {periods} periods", p.name());
        assert_eq!(system, 0, "{} reached the system heap", p.name());
        let measured = periods.saturating_sub(furrow_runtime::process::node::WARM_UP_PERIODS);
        // Counts and periods are of the same status message.
        assert!(
            recycled >= measured,
            "{}: {recycled} recycled allocations in {measured} periods: the count misses sends",
            p.name()
        );
    }
    assert_no_shm(&prefix);
}
