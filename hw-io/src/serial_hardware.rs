//! The real hardware of the hw-io process: an NMEA receiver and a motor controller on serial
//! ports (or the receiver on TCP/UDP), behind the same messages as [`crate::sim_hardware`].
//!
//! - GPS: a reader thread blocks on the port, frames and parses NMEA ([`crate::nmea`]),
//!   assembles one [`GnssFix`] per epoch and hands it over with its receive time, so the
//!   control loop never waits for the receiver. [`SerialHardware::sense`] converts each fix
//!   to the local frame (WGS84 → ECEF → ENU, [`LocalFrame`]) and stamps it with its UTC epoch.
//! - Motor: [`OdriveDriver`] request/reply in the loop: wheel feedback at the start of each
//!   period, the period's wheel speeds after the command. The command watchdog's stop is sent
//!   to the device ([`MotorDriver::stop`]: zero speed, then idle), and the axes are armed again
//!   (with the device's own watchdog) before the next motion and after every reopen.
//!
//! A port that fails is closed and reopened with backoff; every event is counted in
//! [`DeviceStatusMsg`]. Nothing a device sends can make this panic.

use crate::error::Error;
use crate::hardware::{Hardware, Sensed};
use crate::motor::odrive::{OdriveConfig, OdriveDriver};
use crate::motor::MotorDriver;
use crate::nmea::fix::{bearing_to_enu_rad, FixAssembler, GnssFix};
use crate::nmea::UtcTime;
use crate::serial::{Backoff, Connector, NmeaInput, SerialConnector, TcpConnector, UdpConnector};
use furrow_control::config::{Config, OriginMode};
use furrow_control::geodesy::LocalFrame;
use furrow_control::geometry::Twist;
use furrow_control::kinematics::wheel_speeds;
use furrow_control::msg::{fix_quality, DeviceStatusMsg, GpsFixMsg, WheelsMsg};
use std::cell::Cell;
use std::f64::consts::TAU;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::Arc;

use crate::seqlock::SeqCell;
use std::thread::JoinHandle;
use std::time::Duration;

/// A fix's UTC time may differ from the system clock by this much (receive delay, clock
/// error) before it is stamped with its receive time instead.
const MAX_CLOCK_DIFF_NS: i64 = 2_000_000_000;

/// No fix for this long with the port open raises `GPS_SILENT`.
const GPS_SILENT_NS: u64 = 1_000_000_000;

/// Epochs buffered between the reader thread and the loop (the loop takes them every period).
const FIX_QUEUE: usize = 64;

/// Unix time (ns) of a fix whose UTC time of day is `t`, received at `recv_ns`: the instant
/// with that time of day nearest to the receive time (NMEA GGA has no date, and RMC's is not
/// in every epoch). `None` when it is more than 2 s away from `recv_ns`: the receiver's or
/// the system's clock is off.
///
/// ```
/// use furrow_hw_io::nmea::UtcTime;
/// use furrow_hw_io::serial_hardware::fix_unix_ns;
/// // 2024-03-01 23:59:59.9 UTC received 0.15 s later, just after midnight.
/// let recv = 1_709_337_600_050_000_000;
/// let t = UtcTime { hour: 23, minute: 59, second: 59, nanos: 900_000_000 };
/// assert_eq!(fix_unix_ns(t, recv), Some(recv - 150_000_000));
/// assert_eq!(fix_unix_ns(UtcTime { hour: 12, minute: 0, second: 0, nanos: 0 }, recv), None);
/// ```
pub fn fix_unix_ns(t: UtcTime, recv_ns: u64) -> Option<u64> {
    const DAY: i64 = 86_400_000_000_000;
    let tod_fix = (t.seconds_of_day() * 1e9).round() as i64;
    let tod_recv = (recv_ns % DAY as u64) as i64;
    let d = (tod_fix - tod_recv).rem_euclid(DAY);
    let d = if d >= DAY / 2 { d - DAY } else { d };
    (d.abs() <= MAX_CLOCK_DIFF_NS).then(|| (recv_ns as i64 + d) as u64)
}

/// The GPS input, whichever transport it uses.
enum GpsInput {
    Serial(NmeaInput<SerialConnector>),
    Tcp(NmeaInput<TcpConnector>),
    Udp(NmeaInput<UdpConnector>),
}

/// What the reader thread shares besides the fixes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct GpsCounters {
    up: bool,
    reopens: u64,
    open_failures: u64,
    sentences: u64,
    bad_checksum: u64,
    too_long: u64,
    malformed: u64,
    garbage_bytes: u64,
    /// Epochs dropped because the loop did not take them.
    overflow: u64,
}

/// The words of [`GpsCounters`] in the reader thread's [`SeqCell`].
const COUNTER_WORDS: usize = 9;

impl GpsCounters {
    fn to_words(self) -> [u64; COUNTER_WORDS] {
        [
            u64::from(self.up),
            self.reopens,
            self.open_failures,
            self.sentences,
            self.bad_checksum,
            self.too_long,
            self.malformed,
            self.garbage_bytes,
            self.overflow,
        ]
    }

    fn from_words(w: [u64; COUNTER_WORDS]) -> Self {
        GpsCounters {
            up: w[0] != 0,
            reopens: w[1],
            open_failures: w[2],
            sentences: w[3],
            bad_checksum: w[4],
            too_long: w[5],
            malformed: w[6],
            garbage_bytes: w[7],
            overflow: w[8],
        }
    }
}

fn reader_loop<C: Connector>(
    mut input: NmeaInput<C>,
    tx: SyncSender<(GnssFix, u64)>,
    counters: &SeqCell<COUNTER_WORDS>,
    stop: &AtomicBool,
    clock: fn() -> u64,
) {
    let mut asm = FixAssembler::new();
    let mut overflow = 0u64;
    while !stop.load(Ordering::Relaxed) {
        input.poll(Duration::from_millis(50), |s| {
            let now = clock();
            asm.push(&s, |f| {
                if let Err(TrySendError::Full(_)) = tx.try_send((f, now)) {
                    overflow += 1;
                }
            });
        });
        let (up, link) = input.link_state();
        let n = input.nmea_counters();
        counters.write(
            GpsCounters {
                up,
                reopens: link.reopens,
                open_failures: link.open_failures,
                sentences: n.accepted + n.irregular + n.unknown,
                bad_checksum: n.bad_checksum + n.no_checksum,
                too_long: n.too_long,
                malformed: n.malformed + n.interrupted,
                garbage_bytes: input.skipped_bytes(),
                overflow,
            }
            .to_words(),
        );
    }
}

/// Receiver and motor controller of one robot.
pub struct SerialHardware {
    fixes: Receiver<(GnssFix, u64)>,
    /// Published by the reader thread, read by the control loop without a lock (a mutex the
    /// reader held while preempted would stall the loop).
    gps_counters: Arc<SeqCell<COUNTER_WORDS>>,
    /// The last complete copy, kept when a read meets a write in progress.
    gps_seen: Cell<GpsCounters>,
    stop: Arc<AtomicBool>,
    reader: Option<JoinHandle<()>>,
    motor: OdriveDriver<SerialConnector>,
    frame: Option<LocalFrame>,
    origin_alt_m: f64,
    heading_min_speed_mps: f64,
    wheel_radius_m: f64,
    track_width_m: f64,
    ticks_per_rev: f64,
    clock: fn() -> u64,
    armed: bool,
    stop_sent: bool,
    last_opens: u64,
    next_arm_ns: u64,
    last_fix_ns: u64,
    seq_wheels: u64,
    seq_gps: u64,
    seq_status: u64,
    fixes_sent: u64,
    epochs_no_fix: u64,
    fix_time_mismatch: u64,
    last_quality: u32,
    enables: u64,
    superseded: u64,
    /// The last device error, for the log (cleared when read).
    pub last_error: Option<String>,
    /// The receiver and the motor controller, as the config names them.
    names: [String; 2],
}

impl SerialHardware {
    /// Opens nothing yet: the GPS reader thread starts and opens its port, the motor port is
    /// opened on first use. `clock` gives the run's time (ns since the Unix epoch).
    pub fn new(cfg: &Config, clock: fn() -> u64) -> Result<Self, Error> {
        cfg.hw.validate(cfg.sim.control_period_s)?;
        let g = &cfg.hw.gps;
        let backoff = Backoff::default();
        let (input, gps_key) = if let Some(p) = g.port.as_ref().filter(|p| !p.trim().is_empty()) {
            let c = SerialConnector {
                path: p.into(),
                baud: g.baud,
            };
            (
                GpsInput::Serial(NmeaInput::new(c, backoff)),
                format!("hw.gps.port = {p}"),
            )
        } else if let Some(a) = g.tcp.as_ref().filter(|p| !p.trim().is_empty()) {
            let c = TcpConnector {
                address: a.clone(),
                connect_timeout: Duration::from_millis(500),
            };
            (
                GpsInput::Tcp(NmeaInput::new(c, backoff)),
                format!("hw.gps.tcp = {a}"),
            )
        } else {
            let bind = g.udp.clone().unwrap_or_default();
            let key = format!("hw.gps.udp = {bind}");
            (
                GpsInput::Udp(NmeaInput::new(UdpConnector { bind }, backoff)),
                key,
            )
        };
        let names = [
            format!("the GPS receiver ({gps_key})"),
            format!(
                "the motor controller (hw.motor.port = {})",
                cfg.hw.motor.port.clone().unwrap_or_default()
            ),
        ];
        let (tx, fixes) = sync_channel(FIX_QUEUE);
        let gps_counters = Arc::new(SeqCell::default());
        let stop = Arc::new(AtomicBool::new(false));
        let reader = {
            let (c, s) = (Arc::clone(&gps_counters), Arc::clone(&stop));
            std::thread::Builder::new()
                .name("hw-io-gps".into())
                .spawn(move || match input {
                    GpsInput::Serial(i) => reader_loop(i, tx, &c, &s, clock),
                    GpsInput::Tcp(i) => reader_loop(i, tx, &c, &s, clock),
                    GpsInput::Udp(i) => reader_loop(i, tx, &c, &s, clock),
                })
                .map_err(Error::os("cannot start the GPS reader thread"))?
        };
        let m = &cfg.hw.motor;
        let wiring = OdriveConfig {
            left_axis: m.left_axis,
            right_axis: m.right_axis,
            left_sign: m.left_sign,
            right_sign: m.right_sign,
            gear_ratio: m.gear_ratio,
            wheel_radius_m: cfg.robot.wheel_radius_m,
            reply_timeout: Duration::from_secs_f64(m.reply_timeout_ms * 1e-3),
            checksums: m.checksums,
            watchdog_timeout_s: (m.device_watchdog_s > 0.0).then_some(m.device_watchdog_s),
        };
        let motor = OdriveDriver::new(
            SerialConnector {
                path: m.port.clone().unwrap_or_default().into(),
                baud: m.baud,
            },
            backoff,
            wiring,
        )
        .map_err(|e| e.within("hw.motor"))?;
        let frame = (g.origin == OriginMode::Config).then(|| {
            LocalFrame::new(
                cfg.gps.origin_lat_deg,
                cfg.gps.origin_lon_deg,
                cfg.gps.origin_alt_m,
            )
        });
        Ok(SerialHardware {
            fixes,
            gps_counters,
            gps_seen: Cell::new(GpsCounters::default()),
            stop,
            reader: Some(reader),
            motor,
            frame,
            origin_alt_m: cfg.gps.origin_alt_m,
            heading_min_speed_mps: g.heading_min_speed_mps,
            wheel_radius_m: cfg.robot.wheel_radius_m,
            track_width_m: cfg.robot.track_width_m,
            ticks_per_rev: cfg.encoders.ticks_per_rev() as f64,
            clock,
            armed: false,
            stop_sent: false,
            last_opens: 0,
            next_arm_ns: 0,
            last_fix_ns: clock(),
            seq_wheels: 0,
            seq_gps: 0,
            seq_status: 0,
            fixes_sent: 0,
            epochs_no_fix: 0,
            fix_time_mismatch: 0,
            last_quality: fix_quality::NONE,
            enables: 0,
            superseded: 0,
            last_error: None,
            names,
        })
    }

    /// Arms the axes if they are not (start, after a stop, after a reopen); at most every
    /// 0.5 s while the device refuses.
    fn arm(&mut self, now_ns: u64) {
        let opens = self.motor.link_state().1.opens;
        if opens != self.last_opens {
            // A new connection: the device may have been power-cycled with the cable.
            self.armed = false;
        }
        if self.armed || now_ns < self.next_arm_ns {
            return;
        }
        match self.motor.enable() {
            Ok(()) => {
                self.armed = true;
                self.stop_sent = false;
                self.enables += 1;
                self.last_opens = self.motor.link_state().1.opens;
            }
            Err(e) => {
                self.next_arm_ns = now_ns + 500_000_000;
                self.last_error = Some(e.to_string());
            }
        }
    }

    /// Drops the fixes received so far (before the first period: connecting takes seconds, and
    /// those epochs are history).
    pub fn discard_fixes(&mut self) {
        while self.fixes.try_recv().is_ok() {}
    }

    /// The period's wheel feedback and the newest fix, at `now_ns`.
    pub fn sense(&mut self, now_ns: u64) -> Sensed {
        let wheels = match self.motor.read_feedback() {
            Ok(f) => {
                let (l, r) = f.surface_speeds_mps(self.wheel_radius_m);
                let ticks = |a: f64| (a / TAU * self.ticks_per_rev).round() as i64;
                let m = WheelsMsg {
                    seq: self.seq_wheels,
                    valid_ns: now_ns,
                    publish_ns: now_ns,
                    left_mps: l,
                    right_mps: r,
                    left_ticks: ticks(f.left_angle_rad),
                    right_ticks: ticks(f.right_angle_rad),
                    ..Default::default()
                };
                self.seq_wheels += 1;
                Some(m)
            }
            Err(e) => {
                self.armed &= self.motor.link_state().0;
                self.last_error = Some(e.to_string());
                None
            }
        };
        // One fix per period, the newest: an older one of the same period is superseded.
        let mut gps = None;
        while let Ok((fix, recv_ns)) = self.fixes.try_recv() {
            if let Some(m) = self.fix_msg(&fix, recv_ns, now_ns) {
                if gps.replace(m).is_some() {
                    self.superseded += 1;
                }
            }
        }
        if let Some(g) = gps.as_mut() {
            g.seq = self.seq_gps;
            self.seq_gps += 1;
            self.fixes_sent += 1;
        }
        Sensed {
            wheels,
            gps,
            truth: None,
        }
    }

    /// One fix as a message, or `None` without a position.
    fn fix_msg(&mut self, f: &GnssFix, recv_ns: u64, now_ns: u64) -> Option<GpsFixMsg> {
        let (Some(lat), Some(lon)) = (f.lat_deg, f.lon_deg) else {
            self.epochs_no_fix += 1;
            return None;
        };
        if !(lat.is_finite() && lon.is_finite() && lat.abs() <= 90.0 && lon.abs() <= 180.0) {
            self.epochs_no_fix += 1;
            return None;
        }
        let h = f
            .height_m
            .filter(|h| h.is_finite())
            .unwrap_or(self.origin_alt_m);
        let frame = *self
            .frame
            .get_or_insert_with(|| LocalFrame::new(lat, lon, h));
        let enu = frame.to_enu(lat, lon, h);
        let valid_ns = fix_unix_ns(f.time, recv_ns).unwrap_or_else(|| {
            self.fix_time_mismatch += 1;
            recv_ns
        });
        self.last_quality = f.quality.code() as u32;
        self.last_fix_ns = recv_ns;
        let heading = f
            .heading_deg
            .filter(|h| h.is_finite())
            .map(bearing_to_enu_rad);
        let m = GpsFixMsg {
            seq: 0, // set when published
            valid_ns,
            publish_ns: now_ns,
            east: enu.x,
            north: enu.y,
            latitude_deg: lat,
            longitude_deg: lon,
            altitude_m: h,
            sigma_m: f.sigma_m().unwrap_or(2.0),
            course_rad: match (f.course_deg, f.speed_mps) {
                (Some(c), Some(v)) if c.is_finite() && v >= self.heading_min_speed_mps => {
                    bearing_to_enu_rad(c)
                }
                _ => 0.0,
            },
            speed_mps: f.speed_mps.filter(|v| v.is_finite()).unwrap_or(0.0),
            quality: self.last_quality,
            heading_rad: heading.unwrap_or(0.0),
            has_heading: heading.is_some(),
        };
        Some(m)
    }

    /// Applies the period's command `tw`. `stopped`: the command watchdog has fired; once the
    /// ramp reaches zero the device gets its emergency stop (idle), once.
    pub fn actuate(&mut self, tw: Twist, stopped: bool) {
        let now = (self.clock)();
        if stopped && tw.v == 0.0 && tw.omega == 0.0 {
            if !self.stop_sent {
                if let Err(e) = self.motor.stop() {
                    self.last_error = Some(e.to_string());
                }
                // Sent or not, the axes must be armed again before they move.
                self.stop_sent = true;
                self.armed = false;
            }
            return;
        }
        self.arm(now);
        if !self.armed {
            return;
        }
        let (l, r) = wheel_speeds(tw, self.track_width_m);
        if let Err(e) = self.motor.set_wheel_speeds_mps(l, r) {
            self.armed &= self.motor.link_state().0;
            self.last_error = Some(e.to_string());
        }
    }

    /// The reader thread's newest counters, or the last complete copy while it is writing.
    fn gps_now(&self) -> GpsCounters {
        if let Some(w) = self.gps_counters.read() {
            self.gps_seen.set(GpsCounters::from_words(w));
        }
        self.gps_seen.get()
    }

    /// Bits `GPS_PORT_DOWN`, `MOTOR_PORT_DOWN` of the ports not open now.
    pub fn ports_down(&self) -> u32 {
        use furrow_control::msg::status_flags::{GPS_PORT_DOWN, MOTOR_PORT_DOWN};
        let mut f = 0;
        if !self.gps_now().up {
            f |= GPS_PORT_DOWN;
        }
        if !self.motor.link_state().0 {
            f |= MOTOR_PORT_DOWN;
        }
        f
    }

    /// Flags of [`furrow_control::msg::status_flags`] for the devices now: the ports down, a
    /// silent receiver, a motor controller not armed.
    pub fn flags(&self, now_ns: u64) -> u32 {
        use furrow_control::msg::status_flags::{GPS_PORT_DOWN, GPS_SILENT, MOTOR_PORT_DOWN};
        let mut f = self.ports_down();
        if f & GPS_PORT_DOWN == 0 && now_ns.saturating_sub(self.last_fix_ns) > GPS_SILENT_NS {
            f |= GPS_SILENT;
        }
        if !self.armed && !self.stop_sent {
            f |= MOTOR_PORT_DOWN;
        }
        f
    }

    /// Counters of both devices, stamped `now_ns`.
    pub fn status(&mut self, now_ns: u64) -> DeviceStatusMsg {
        let g = self.gps_now();
        let (motor_up, m) = self.motor.link_state();
        let mc = self.motor.counters();
        let s = DeviceStatusMsg {
            seq: self.seq_status,
            valid_ns: now_ns,
            publish_ns: now_ns,
            gps_up: g.up,
            gps_reopens: g.reopens,
            gps_open_failures: g.open_failures,
            nmea_sentences: g.sentences,
            nmea_bad_checksum: g.bad_checksum,
            nmea_too_long: g.too_long,
            nmea_malformed: g.malformed,
            nmea_garbage_bytes: g.garbage_bytes,
            fixes: self.fixes_sent,
            epochs_no_fix: self.epochs_no_fix,
            fixes_overflow: g.overflow + self.superseded,
            fix_time_mismatch: self.fix_time_mismatch,
            last_quality: self.last_quality,
            motor_up,
            motor_reopens: m.reopens,
            motor_open_failures: m.open_failures,
            motor_commands: mc.commands,
            motor_feedback_ok: mc.feedback_ok,
            motor_timeouts: mc.reply_timeouts,
            motor_bad_replies: mc.bad_replies + mc.device_errors,
            motor_stops: mc.stops,
            motor_enables: self.enables,
        };
        self.seq_status += 1;
        s
    }

    /// Stops the wheels (emergency stop to the device) and the reader thread.
    pub fn shutdown(&mut self) {
        if !self.stop_sent {
            if let Err(e) = self.motor.stop() {
                self.last_error = Some(e.to_string());
            }
            self.stop_sent = true;
        }
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.reader.take() {
            let _ = h.join();
        }
    }
}

impl Hardware for SerialHardware {
    fn simulated(&self) -> bool {
        false
    }

    fn sense(&mut self, now_ns: u64) -> Sensed {
        SerialHardware::sense(self, now_ns)
    }

    fn actuate(&mut self, cmd: Twist, stopped: bool) {
        SerialHardware::actuate(self, cmd, stopped)
    }

    fn flags(&self, now_ns: u64) -> u32 {
        SerialHardware::flags(self, now_ns)
    }

    fn ports_down(&self) -> u32 {
        SerialHardware::ports_down(self)
    }

    fn describe_ports(&self, bits: u32) -> String {
        use furrow_control::msg::status_flags::{GPS_PORT_DOWN, MOTOR_PORT_DOWN};
        [
            (GPS_PORT_DOWN, &self.names[0]),
            (MOTOR_PORT_DOWN, &self.names[1]),
        ]
        .iter()
        .filter(|(b, _)| bits & b != 0)
        .map(|(_, n)| n.as_str())
        .collect::<Vec<_>>()
        .join(" and ")
    }

    fn device_status(&mut self, now_ns: u64) -> Option<DeviceStatusMsg> {
        Some(self.status(now_ns))
    }

    fn take_error(&mut self) -> Option<String> {
        self.last_error.take()
    }

    /// Connecting takes seconds: the fixes received meanwhile are history.
    fn start(&mut self) {
        self.discard_fixes();
    }

    fn shutdown(&mut self) {
        SerialHardware::shutdown(self)
    }
}

impl Drop for SerialHardware {
    fn drop(&mut self) {
        self.shutdown();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The counters cross the thread boundary as words and come back unchanged.
        #[test]
        fn counters_round_trip_through_words(up in any::<bool>(), w in proptest::array::uniform8(any::<u64>())) {
            let c = GpsCounters {
                up,
                reopens: w[0],
                open_failures: w[1],
                sentences: w[2],
                bad_checksum: w[3],
                too_long: w[4],
                malformed: w[5],
                garbage_bytes: w[6],
                overflow: w[7],
            };
            prop_assert_eq!(GpsCounters::from_words(c.to_words()), c);
        }
    }
}
