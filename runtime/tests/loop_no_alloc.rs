//! Heap allocations of one iteration of the estimator, reference and controller process loops —
//! receive over iceoryx2, step the node, send over iceoryx2 — after start-up (10 000
//! iterations, counting global allocator, this thread only). The nodes and our channel wrapper
//! allocate nothing; iceoryx2 0.10's `Notifier::notify` (the event that wakes a receiver)
//! allocates once per call — measured by skipping the notify, which left no allocation — so an
//! iteration with 6 sends makes exactly 6. The test pins that figure: a change in either
//! direction (our code allocating, or iceoryx2 no longer allocating) fails it. The hw-io side's
//! plant and sensors are covered by hw-io/tests/no_alloc.rs.

use std::time::Duration;

use furrow_runtime::config::from_str;
use furrow_runtime::ipc::Bus;
use furrow_runtime::msg::{topic, CommandMsg, PoseMsg, ReferenceMsg, TrackingErrorMsg, WheelsMsg};
use furrow_runtime::node::{ControllerNode, EstimatorNode, ReferenceNode};

#[path = "../../tests/support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::{count_allocations, Counting};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn process_loop_allocates_only_in_iceoryx2_notify() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let text = std::fs::read_to_string(dir.join("field-circle-7m.toml")).unwrap();
    let cfg = from_str(
        &text,
        "field-circle-7m.toml",
        &dir,
        &["estimator.kind=ekf".to_string()],
    )
    .unwrap();
    let prefix = format!("furrow_test_loopalloc_{}_", std::process::id());
    // Removes what this test's iceoryx2 node left in /dev/shm, also when an assertion fails.
    struct Cleanup(String);
    impl Drop for Cleanup {
        fn drop(&mut self) {
            furrow_runtime::ipc::remove_prefix_files(&self.0);
        }
    }
    let _cleanup = Cleanup(prefix.clone());
    let bus = Bus::new("alloc", "test", Some(&prefix)).unwrap();
    // The channels of the three processes, both ends in this thread.
    let truth_tx = bus.sender::<PoseMsg>(topic::POSE_TRUTH).unwrap();
    let truth_rx = bus.receiver::<PoseMsg>(topic::POSE_TRUTH).unwrap();
    let wheels_tx = bus.sender::<WheelsMsg>(topic::WHEELS).unwrap();
    let wheels_rx = bus.receiver::<WheelsMsg>(topic::WHEELS).unwrap();
    let pose_tx = bus.sender::<PoseMsg>(topic::POSE).unwrap();
    let pose_rx = bus.receiver::<PoseMsg>(topic::POSE).unwrap();
    let ref_tx = bus.sender::<ReferenceMsg>(topic::REFERENCE).unwrap();
    let ref_rx = bus.receiver::<ReferenceMsg>(topic::REFERENCE).unwrap();
    let err_tx = bus
        .sender::<TrackingErrorMsg>(topic::TRACKING_ERROR)
        .unwrap();
    let cmd_tx = bus.sender::<CommandMsg>(topic::COMMAND).unwrap();
    let cmd_rx = bus.receiver::<CommandMsg>(topic::COMMAND).unwrap();
    for s in [&truth_tx, &pose_tx] {
        s.update_connections().unwrap();
    }
    wheels_tx.update_connections().unwrap();
    ref_tx.update_connections().unwrap();
    err_tx.update_connections().unwrap();
    cmd_tx.update_connections().unwrap();
    let origin = 0;
    let mut est = EstimatorNode::new(&cfg, origin).unwrap();
    let mut refn = ReferenceNode::new(&cfg, origin).unwrap();
    let mut ctl = ControllerNode::new(&cfg, f64::INFINITY).unwrap();
    let mut iteration = |k: u64| {
        let ns = k * 10_000_000;
        let truth = PoseMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns,
            x: 7.0,
            theta: 1.6,
            ..Default::default()
        };
        let w = WheelsMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns,
            left_mps: 1.0,
            right_mps: 1.05,
            ..Default::default()
        };
        wheels_tx.send(&w).unwrap();
        truth_tx.send(&truth).unwrap();
        // estimator
        let t = truth_rx.wait(Duration::from_millis(100)).unwrap().unwrap();
        while let Some(w) = wheels_rx.try_recv().unwrap() {
            est.on_wheels(&w);
        }
        pose_tx.send(&est.pose(&t)).unwrap();
        // reference
        let p = pose_rx.wait(Duration::from_millis(100)).unwrap().unwrap();
        ref_tx.send(&refn.step(&p)).unwrap();
        // controller
        let r = ref_rx.wait(Duration::from_millis(100)).unwrap().unwrap();
        let (e, c) = ctl.step(&p, &r, ns);
        err_tx.send(&e).unwrap();
        cmd_tx.send(&c).unwrap();
        // hw-io takes the command
        assert_eq!(
            cmd_rx
                .wait(Duration::from_millis(100))
                .unwrap()
                .unwrap()
                .seq,
            k
        );
    };
    // Start-up: the first iterations may set up lazily.
    for k in 0..10 {
        iteration(k);
    }
    let n = count_allocations(|| {
        for k in 10..10_010 {
            iteration(k);
        }
    });
    drop(iteration);
    let sends_per_iteration = 6;
    assert_eq!(
        n,
        sends_per_iteration * 10_000,
        "{n} heap allocations in 10 000 loop iterations"
    );
    // Guard: the counter counts.
    assert!(count_allocations(|| drop(std::hint::black_box(vec![0u8; 8]))) >= 1);
    drop(bus);
}
