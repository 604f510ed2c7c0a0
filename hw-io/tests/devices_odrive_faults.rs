//! The ODrive driver against a misbehaving device on a real pseudo-terminal: garbage, a wrong
//! checksum, an error message, a reply split across writes, an over-long line, a reply later
//! than the timeout. Each is an error (or is skipped) and counted; none is a panic or a
//! misread wheel speed.

use furrow_hw_io::motor::odrive::protocol::{checksum, Request};
use furrow_hw_io::motor::odrive::{OdriveConfig, OdriveDriver};
use furrow_hw_io::motor::MotorDriver;
use furrow_hw_io::serial::{Backoff, LineSplitter, SerialConnector};
use furrow_hw_io::Error;
use serialport::{SerialPort, TTYPort};
use std::f64::consts::TAU;
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn reply(text: &str) -> Vec<u8> {
    format!("{text}*{}\r\n", checksum(text.as_bytes())).into_bytes()
}

/// What the device does with the n-th `f` request (0-based). `read_feedback` sends both
/// axes' requests in one write (2c left, 2c + 1 right for call c) and reads the replies in order.
fn script(n: usize, port: &mut TTYPort) {
    let w = |p: &mut TTYPort, b: &[u8]| {
        p.write_all(b).unwrap();
        p.flush().unwrap();
    };
    match n {
        // Call 1: a garbage line for the left axis, then nothing: the driver times out.
        0 => w(port, b"\xff\xfe\x01garbage\r\n"),
        1 => {}
        // Call 2: the left reply has a wrong checksum; the right one, good, is left unread
        // and discarded as stale before the next request.
        2 => w(port, b"1.000000 2.000000*99\r\n"),
        3 => w(port, &reply("7.000000 7.000000")),
        // Call 3: the device does not understand.
        4 => w(port, b"unknown command\r\n"),
        5 => {}
        // Call 4: left reply split in two writes; right reply after an over-long junk line.
        6 => {
            let r = reply("0.500000 1.500000");
            w(port, &r[..7]);
            std::thread::sleep(Duration::from_millis(20));
            w(port, &r[7..]);
        }
        7 => {
            w(port, &[b'x'; 300]);
            w(port, b"\r\n");
            w(port, &reply("-0.250000 -0.750000"));
        }
        // Call 5: both replies come 250 ms late (timeout 150 ms).
        8 => {
            std::thread::sleep(Duration::from_millis(250));
            w(port, &reply("9.000000 9.000000"));
        }
        9 => w(port, &reply("9.000000 9.000000")),
        // Call 6: good replies; the late ones must have been discarded, not taken for these.
        _ => w(port, &reply("1.000000 1.000000")),
    }
}

#[test]
fn misbehaving_device_is_survived_and_counted() {
    let (mut master, slave) = TTYPort::pair().expect("pseudo-terminal pair");
    let path = slave.name().unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let device_done = Arc::clone(&done);
    let device = std::thread::spawn(move || {
        let _slave = slave; // keep the terminal raw and alive
        let mut split = LineSplitter::new();
        let mut buf = [0u8; 256];
        let mut n_f = 0;
        let mut requests = Vec::new();
        let until = Instant::now() + Duration::from_secs(20);
        master.set_timeout(Duration::from_millis(50)).unwrap();
        // Runs until the driver is done: closing the master earlier would hang up the terminal
        // under the driver's last read.
        while !device_done.load(Ordering::Relaxed) && Instant::now() < until {
            let Ok(k) = master.read(&mut buf) else {
                continue;
            };
            let mut lines = Vec::new();
            split.push(&buf[..k], |l| lines.push(l.as_str().to_string()));
            for l in lines {
                // Every request the driver sends is well-formed and checksummed.
                let (req, cs) = Request::parse(&l).expect("driver sent a bad request");
                assert!(cs, "{l}");
                requests.push(req);
                if let Request::Feedback { .. } = req {
                    script(n_f, &mut master);
                    n_f += 1;
                }
            }
        }
        requests
    });
    let mut m = OdriveDriver::new(
        SerialConnector {
            path: path.into(),
            baud: 115_200,
        },
        Backoff::default(),
        OdriveConfig {
            reply_timeout: Duration::from_millis(150),
            ..OdriveConfig::new(0.2)
        },
    )
    .unwrap();

    let e1 = m.read_feedback().unwrap_err();
    assert!(matches!(e1, Error::Timeout(_)), "{e1}");
    let e2 = m.read_feedback().unwrap_err();
    assert!(
        matches!(e2, Error::Protocol(_)) && e2.to_string().contains("checksum"),
        "{e2}"
    );
    let e3 = m.read_feedback().unwrap_err();
    assert!(e3.to_string().contains("unknown command"), "{e3}");
    let f = m
        .read_feedback()
        .expect("split and over-long lines are handled");
    // Left axis +1, right axis mirrored (−1): turns → wheel rad.
    assert!((f.left_angle_rad - 0.5 * TAU).abs() < 1e-12);
    assert!((f.left_speed_radps - 1.5 * TAU).abs() < 1e-12);
    assert!((f.right_angle_rad - 0.25 * TAU).abs() < 1e-12);
    assert!((f.right_speed_radps - 0.75 * TAU).abs() < 1e-12);
    let e5 = m.read_feedback().unwrap_err();
    assert!(matches!(e5, Error::Timeout(_)), "{e5}");
    // Let the late reply arrive before the next request: it is discarded as stale.
    std::thread::sleep(Duration::from_millis(300));
    let f = m.read_feedback().unwrap();
    assert!(
        (f.left_angle_rad - TAU).abs() < 1e-12,
        "late reply misread: {f:?}"
    );

    let c = m.counters();
    let lines = m.line_counters();
    eprintln!("{c:?}\n{lines:?}\n{:?}", m.link_status().counters);
    assert_eq!(c.reply_timeouts, 2);
    assert_eq!(c.bad_replies, 1);
    assert_eq!(c.device_errors, 1);
    // The right reply of call 2 and both late replies of call 5.
    assert_eq!(c.stale_lines, 3);
    assert_eq!(c.feedback_ok, 2);
    assert_eq!(lines.garbage, 1);
    assert_eq!(lines.too_long, 1);
    drop(m);
    done.store(true, Ordering::Relaxed);
    let requests = device.join().unwrap();
    // 6 calls, each asking for both axes at once.
    assert_eq!(requests.len(), 12);
}
