//! Bad input to `furrow sim` gives a clear error and a non-zero exit, never a panic, and
//! writes nothing.

mod common;
use common::{fails_with, fresh_dir};

#[test]
fn bad_configs_are_reported_with_file_field_and_fix() {
    let dir = fresh_dir("bad_configs");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let base = std::fs::read_to_string(common::root().join("configs/row-offset.toml")).unwrap();

    let unknown = dir.join("unknown.toml");
    std::fs::write(
        &unknown,
        base.replace("[plant]", "[plant]\nmud_depth_m = 0.1"),
    )
    .unwrap();
    fails_with(
        &["sim", unknown.to_str().unwrap(), "--out", o],
        &["unknown.toml", "unknown field `mud_depth_m`", "line"],
    );

    fails_with(
        &[
            "sim",
            "configs/row-offset.toml",
            "--out",
            o,
            "--set",
            "controller.k1=-3",
        ],
        &[
            "configs/row-offset.toml",
            "controller.k1 must be > 0, got -3",
        ],
    );
    fails_with(
        &[
            "sim",
            "configs/row-offset.toml",
            "--out",
            o,
            "--set",
            "controller.kind=lqr",
        ],
        &[
            "unknown variant `lqr`",
            "xue2018",
            "smc",
            "kanayama",
            "pure_pursuit",
            "stanley",
        ],
    );
    fails_with(
        &["sim", "configs/does-not-exist.toml", "--out", o],
        &["configs/does-not-exist.toml", "cannot read"],
    );

    let broken = dir.join("broken.toml");
    std::fs::write(&broken, "[robot\nname = 1").unwrap();
    fails_with(
        &["sim", broken.to_str().unwrap(), "--out", o],
        &["broken.toml"],
    );

    let csv = dir.join("path.csv");
    std::fs::write(&csv, "x,y\n0,0\n1,abc\n").unwrap();
    let poly = dir.join("poly.toml");
    std::fs::write(
        &poly,
        base.replace(
            "kind = \"line\"",
            "kind = \"polyline\"\nfile = \"path.csv\"",
        )
        .replace("a_m = [0.0, 0.0]\n", "")
        .replace("b_m = [100.0, 0.0]\n", ""),
    )
    .unwrap();
    fails_with(
        &["sim", poly.to_str().unwrap(), "--out", o],
        &["path.csv", "line 3"],
    );

    assert!(
        !out.join("run.mcap").exists(),
        "a rejected config must not create a log"
    );
}

#[test]
fn bad_hardware_sections_name_the_field_and_the_fix() {
    let dir = fresh_dir("bad_hw");
    let o = dir.join("out");
    let o = o.to_str().unwrap();
    let field = "configs/field-circle-7m.toml";
    let serial = |extra: &[&str], expected: &[&str]| {
        let mut args = vec!["run", field, "--out", o, "--set", "hw.kind=serial"];
        for e in extra {
            args.extend(["--set", e]);
        }
        fails_with(&args, expected);
    };
    serial(
        &["hw.gps.tcp=10.0.0.2:2101"],
        &[field, "hw.gps: set exactly one of port", "got 2"],
    );
    serial(
        &["hw.gps.baud=12345"],
        &["hw.gps.baud must be one of", "got 12345"],
    );
    serial(
        &["hw.motor.port="],
        &["hw.motor.port", "serial device is needed"],
    );
    serial(
        &["hw.motor.left_axis=1"],
        &["left_axis and right_axis must be 0 and 1", "got 1 and 1"],
    );
    serial(
        &["hw.motor.reply_timeout_ms=9"],
        &["reply_timeout_ms must be in (0, 4.00]", "got 9"],
    );
    serial(
        &["estimator.kind=truth"],
        &["estimator.kind = \"truth\" needs the simulated hardware"],
    );
    serial(
        &["estimator.min_fix_quality=rtk"],
        &["unknown variant `rtk`", "rtk_fixed"],
    );
    // Real devices cannot wait for a simulated clock.
    fails_with(
        &[
            "run",
            field,
            "--out",
            o,
            "--set",
            "hw.kind=serial",
            "--clock",
            "lockstep",
        ],
        &["use --clock realtime"],
    );
    assert!(
        !dir.join("out").join("run.mcap").exists(),
        "nothing written"
    );
}

/// `[[params]]` and `[live]`: each mistake named with its entry, the field and the fix.
#[test]
fn bad_parameter_changes_live_and_ros2_settings_are_reported() {
    let dir = fresh_dir("bad_params");
    let o = dir.join("out");
    let o = o.to_str().unwrap();
    for (set, expected) in [
        (
            r#"params=[{ at_s = 5.0, set = { "controller.kx" = 1.0 } }]"#,
            &[
                "params[0].set",
                "controller.kx cannot be changed while smc drives",
                "the live parameters are controller.k1",
            ][..],
        ),
        (
            r#"params=[{ at_s = 1.0, set = { "controller.k1" = -1.0 } }]"#,
            &["params[0].set: controller.k1 must be > 0, got -1"][..],
        ),
        (
            r#"params=[{ at_s = 1.0, set = { "controller.k1" = 1.0 } }, { at_s = 500.0, set = { "controller.k2" = 1.0 } }]"#,
            &["params[1].at_s must be < sim.duration_s"][..],
        ),
        (
            r#"params=[{ at_s = 1.0, set = {} }]"#,
            &["params[0].set is empty"][..],
        ),
        (
            r#"live.every={ "/nope" = 2 }"#,
            &[
                "live.every: \"/nope\" is not a channel of the live view",
                "/pose",
            ][..],
        ),
        (
            r#"live.every={ "/wheels" = 0 }"#,
            &["live.every.\"/wheels\" must be at least 1"][..],
        ),
        (
            "live.backlog=0",
            &["live.backlog must be between 1 and 1048576"][..],
        ),
        (
            "ros2.domain_id=233",
            &["ros2.domain_id must be between 0 and 232"][..],
        ),
        (
            r#"ros2.command_source="teleop""#,
            &["ros2.command_source = \"teleop\" needs ros2.teleop = true"][..],
        ),
        (
            r#"ros2.command_source="joystick""#,
            &["unknown variant `joystick`", "controller", "teleop"][..],
        ),
        (
            "ros2.teleop_timeout_s=0",
            &["ros2.teleop_timeout_s must be above 0 and at most 10 s"][..],
        ),
    ] {
        let mut wants = vec!["configs/row-offset.toml"];
        wants.extend_from_slice(expected);
        fails_with(
            &[
                "sim",
                "configs/row-offset.toml",
                "--out",
                o,
                "--set",
                "controller.kind=smc",
                "--set",
                set,
            ],
            &wants,
        );
    }
    assert!(!dir.join("out").exists(), "nothing is written");
}

/// Teleop takes commands on the wall clock: a lockstep run with it is refused before it starts,
/// with the fix.
#[test]
fn teleop_in_lockstep_is_refused() {
    let dir = fresh_dir("teleop_lockstep");
    let o = dir.join("out");
    fails_with(
        &[
            "run",
            "configs/row-offset.toml",
            "--out",
            o.to_str().unwrap(),
            "--prefix",
            "teleop_lockstep",
            "--set",
            "ros2.teleop=true",
        ],
        &[
            "ros2.teleop takes commands on the wall clock",
            "--clock realtime",
        ],
    );
    common::assert_no_shm("teleop_lockstep");
}
