//! Heap allocations of one iteration of the hw-io, estimator, reference and controller process
//! loops — sense, receive over iceoryx2, step the node, send over iceoryx2, apply the command
//! through the watchdog — after start-up (10 000 iterations, this thread only, with two
//! scripted parameter changes), with the allocator the `furrow` binary uses
//! ([`Recycling`]). The nodes and our channel wrapper allocate nothing; iceoryx2 0.10's
//! `Publisher::loan_uninit` allocates one small `Rc` per sample (found with a backtrace at the
//! allocation; `receive`, `notify` and the listener allocate nothing), freed on `send`: the
//! recycling allocator serves it from the thread's free list, so not one of them reaches the
//! system heap. The test pins both figures: 6 sends, 6 recycled blocks per iteration, 0 system
//! allocations. The hw-io side's plant and sensors are covered by hw-io/tests/no_alloc.rs.

use std::time::Duration;

use furrow_control::geometry::Twist;
use furrow_control::msg::{
    topic, CommandMsg, GpsFixMsg, PoseMsg, ReferenceMsg, TrackingErrorMsg, WheelsMsg,
};
use furrow_control::node::{ControllerNode, EstimatorNode, ReferenceNode};
use furrow_control::watchdog::CommandWatchdog;
use furrow_control::Scenario;
use furrow_hw_io::sim_hardware::SimHardware;
use furrow_hw_io::Hardware;
use furrow_runtime::ipc::Bus;

use furrow_runtime::recycling_alloc::{count, Recycling};

#[global_allocator]
static GLOBAL: Recycling = Recycling;

#[test]
fn process_loop_never_reaches_the_system_heap() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    // The field circle with the EKF, a scripted RTK-float window (30–50 s, inside the
    // 100 s measured) and the gyro: field events and the gyro allocate nothing either.
    let text = std::fs::read_to_string(dir.join("field-float.toml")).unwrap();
    let scenario = Scenario::from_str(
        &text,
        "field-float.toml",
        &dir,
        &[
            "gyro.enabled=true".to_string(),
            "gyro.noise_sigma_radps=0.01".to_string(),
            // Two scripted parameter changes inside the measured window: building the law
            // again allocates nothing either.
            r#"params=[{ at_s = 20.0, set = { "controller.k1" = 0.7 } }, { at_s = 60.0, set = { "controller.c" = 3.0, "runtime.max_dead_reckoning_s" = 2.0 } }]"#.to_string(),
        ],
    )
    .unwrap();
    let cfg = &scenario.config;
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
    let gps_tx = bus.sender::<GpsFixMsg>(topic::GPS).unwrap();
    let gps_rx = bus.receiver::<GpsFixMsg>(topic::GPS).unwrap();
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
    gps_tx.update_connections().unwrap();
    ref_tx.update_connections().unwrap();
    err_tx.update_connections().unwrap();
    cmd_tx.update_connections().unwrap();
    let origin = 0;
    let mut est = EstimatorNode::new(cfg, origin).unwrap();
    let mut refn = ReferenceNode::new(&scenario, origin).unwrap();
    let mut ctl = ControllerNode::new(&scenario, f64::INFINITY);
    let mut hw = SimHardware::new(&scenario, origin).unwrap();
    let mut watchdog = CommandWatchdog::new(
        cfg.runtime.command_timeout_s,
        cfg.robot.track_width_m,
        cfg.robot.max_wheel_accel_mps2,
    );
    let dt = cfg.sim.control_period_s;
    let mut applied = 0;
    let mut iteration = |k: u64| {
        // hw-io senses (5 Hz GPS, encoders every period) and publishes
        let ns = hw.now_ns();
        let s = hw.sense(ns);
        if let Some(w) = &s.wheels {
            wheels_tx.send(w).unwrap();
        }
        if let Some(g) = &s.gps {
            gps_tx.send(g).unwrap();
        }
        truth_tx.send(s.truth.as_ref().unwrap()).unwrap();
        // estimator
        let t = truth_rx.wait(Duration::from_millis(100)).unwrap().unwrap();
        while let Some(w) = wheels_rx.try_recv().unwrap() {
            est.on_wheels(&w);
        }
        while let Some(g) = gps_rx.try_recv().unwrap() {
            est.on_gps(&g);
        }
        pose_tx.send(&est.pose(&t)).unwrap();
        // reference
        let p = pose_rx.wait(Duration::from_millis(100)).unwrap().unwrap();
        ref_tx.send(&refn.step(&p)).unwrap();
        // controller
        let r = ref_rx.wait(Duration::from_millis(100)).unwrap().unwrap();
        let (e, c) = ctl.step(&p, &r, ns);
        applied += ctl.take_applied().count();
        err_tx.send(&e).unwrap();
        cmd_tx.send(&c).unwrap();
        // hw-io takes the command and applies it
        let c = cmd_rx.wait(Duration::from_millis(100)).unwrap().unwrap();
        assert_eq!(c.seq, k);
        watchdog.on_command(&c, ns);
        let (tw, _) = watchdog.output(ns, dt);
        hw.actuate(
            Twist {
                v: tw.v,
                omega: tw.omega,
            },
            false,
        );
    };
    // Start-up: the first iterations may set up lazily.
    for k in 0..10 {
        iteration(k);
    }
    let n = count(|| {
        for k in 10..10_010 {
            iteration(k);
        }
    });
    assert_eq!(applied, 3, "the scripted changes were applied");
    // wheels, truth, pose, reference, error, command every period; a fix every 20th.
    let sends = 6 * 10_000 + 10_000 / 20;
    assert_eq!(
        (n.calls, n.system),
        (sends, 0),
        "allocations in 10 000 loop iterations (asked for, from the system)"
    );
    // Guard: the counter counts what reaches the system.
    assert_eq!(
        count(|| drop(std::hint::black_box(vec![0u8; 4096]))).system,
        1
    );
    drop(bus);
}
