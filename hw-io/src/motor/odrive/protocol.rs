//! The ODrive ASCII protocol, both sides, as pure functions: no I/O, no panic on any input.
//!
//! Firmware 0.5 and later ("ASCII protocol" page of the ODrive documentation); lines end in
//! `\n` (commands) and `\r\n` (replies). Velocities are motor turns per second, positions
//! motor turns, torques N·m.
//!
//! | request | meaning | reply |
//! | --- | --- | --- |
//! | `v <axis> <turns/s> <torque_ff>` | velocity setpoint (also feeds the watchdog) | none |
//! | `f <axis>` | feedback | `<pos turns> <vel turns/s>` |
//! | `u <axis>` | feed the axis watchdog | none |
//! | `r <property>` | read, e.g. `vbus_voltage`, `axis0.current_state` | the value |
//! | `w <property> <value>` | write, e.g. `axis0.requested_state 8` (closed loop), `1` (idle) | none |
//! | `sc` | clear errors | none |
//!
//! Optional integrity check (GCode style): a request may end in `*<cs>` where `cs` is the XOR
//! of all bytes before `*`, in decimal; the device then ends its reply the same way. On a
//! noisy cable this turns a corrupted reply into a detected error instead of a wrong wheel
//! speed, so [`super::OdriveDriver`] uses it by default. A device that does not understand a
//! request answers `unknown command` / `invalid property` / `invalid command format`.

use core::fmt::Write;

/// Longest property path accepted (`axis0.controller.config.vel_limit` is 34).
pub const MAX_PROPERTY: usize = 63;

/// Axis state "idle" (`AXIS_STATE_IDLE`).
pub const AXIS_STATE_IDLE: u8 = 1;
/// Axis state "closed-loop control" (`AXIS_STATE_CLOSED_LOOP_CONTROL`).
pub const AXIS_STATE_CLOSED_LOOP: u8 = 8;

/// A property path such as `axis0.requested_state`, in a fixed buffer.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Property {
    buf: [u8; MAX_PROPERTY],
    len: u8,
}

impl Property {
    /// `None` unless 1–63 characters of `[A-Za-z0-9_.]`.
    pub fn new(name: &str) -> Option<Property> {
        let b = name.as_bytes();
        if b.is_empty()
            || b.len() > MAX_PROPERTY
            || !b
                .iter()
                .all(|c| c.is_ascii_alphanumeric() || *c == b'_' || *c == b'.')
        {
            return None;
        }
        let mut buf = [0u8; MAX_PROPERTY];
        buf[..b.len()].copy_from_slice(b);
        Some(Property {
            buf,
            len: b.len() as u8,
        })
    }

    /// The path.
    pub fn as_str(&self) -> &str {
        core::str::from_utf8(&self.buf[..self.len as usize]).unwrap_or("")
    }
}

impl core::fmt::Debug for Property {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

/// One request line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Request {
    /// `v axis vel torque_ff`.
    Velocity {
        /// Axis number.
        axis: u8,
        /// Motor turns per second.
        turns_per_s: f64,
        /// Torque feed-forward (N·m).
        torque_ff: f64,
    },
    /// `f axis`.
    Feedback {
        /// Axis number.
        axis: u8,
    },
    /// `u axis`.
    FeedWatchdog {
        /// Axis number.
        axis: u8,
    },
    /// `r property`.
    Read(Property),
    /// `w property value`.
    Write(Property, f64),
    /// `sc`.
    ClearErrors,
}

/// Why a line could not be understood.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProtocolError {
    /// Nothing but spaces.
    Empty,
    /// `*cs` present but not a number, or not matching the bytes before it.
    BadChecksum,
    /// A checksum was required and is missing.
    NoChecksum,
    /// A field is missing or is not a finite number / valid axis / property.
    BadField,
    /// More fields than the reply or request has.
    ExtraField,
    /// The first word is not a known command.
    UnknownCommand,
    /// The device answered with an error message (`unknown command`, `invalid property`, …).
    DeviceError,
}

impl core::fmt::Display for ProtocolError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            ProtocolError::Empty => "empty line",
            ProtocolError::BadChecksum => "checksum wrong",
            ProtocolError::NoChecksum => "checksum missing",
            ProtocolError::BadField => "a field is missing or not a finite number",
            ProtocolError::ExtraField => "too many fields",
            ProtocolError::UnknownCommand => "unknown command",
            ProtocolError::DeviceError => "the device reported an error",
        })
    }
}

/// XOR of `bytes`.
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0u8, |a, &b| a ^ b)
}

/// Splits `text*cs` into `text`, verifying `cs`; a line without `*` is returned as is with
/// `false`.
///
/// ```
/// use furrow_hw_io::motor::odrive::protocol::split_checksum;
/// assert_eq!(split_checksum("f 0*118"), Ok(("f 0", true)));
/// assert!(split_checksum("f 0*119").is_err());
/// assert_eq!(split_checksum("f 0"), Ok(("f 0", false)));
/// ```
pub fn split_checksum(line: &str) -> Result<(&str, bool), ProtocolError> {
    match line.rfind('*') {
        None => Ok((line, false)),
        Some(star) => {
            let (text, cs) = (&line[..star], line[star + 1..].trim());
            let cs: u8 = cs.parse().map_err(|_| ProtocolError::BadChecksum)?;
            if checksum(text.as_bytes()) == cs {
                Ok((text, true))
            } else {
                Err(ProtocolError::BadChecksum)
            }
        }
    }
}

fn finite(s: &str) -> Result<f64, ProtocolError> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(ProtocolError::BadField),
    }
}

fn axis(s: Option<&str>) -> Result<u8, ProtocolError> {
    s.and_then(|a| a.parse::<u8>().ok())
        .ok_or(ProtocolError::BadField)
}

impl Request {
    /// Appends the request line, with `*cs` when `with_checksum`, and `\n`.
    ///
    /// ```
    /// use furrow_hw_io::motor::odrive::protocol::Request;
    /// let mut s = String::new();
    /// Request::Velocity { axis: 1, turns_per_s: -2.5, torque_ff: 0.0 }.encode(false, &mut s);
    /// Request::Feedback { axis: 0 }.encode(true, &mut s);
    /// assert_eq!(s, "v 1 -2.500000 0.000000\nf 0*118\n");
    /// ```
    pub fn encode(&self, with_checksum: bool, out: &mut String) {
        let start = out.len();
        let _ = match self {
            Request::Velocity {
                axis,
                turns_per_s,
                torque_ff,
            } => write!(out, "v {axis} {turns_per_s:.6} {torque_ff:.6}"),
            Request::Feedback { axis } => write!(out, "f {axis}"),
            Request::FeedWatchdog { axis } => write!(out, "u {axis}"),
            Request::Read(p) => write!(out, "r {}", p.as_str()),
            Request::Write(p, v) => {
                if v.fract() == 0.0 && v.abs() < 1e15 {
                    write!(out, "w {} {}", p.as_str(), *v as i64)
                } else {
                    write!(out, "w {} {v}", p.as_str())
                }
            }
            Request::ClearErrors => write!(out, "sc"),
        };
        if with_checksum {
            let cs = checksum(&out.as_bytes()[start..]);
            let _ = write!(out, "*{cs}");
        }
        out.push('\n');
    }

    /// Parses a request line (device side: the emulator), terminator removed. Returns the
    /// request and whether it carried a (correct) checksum.
    ///
    /// ```
    /// use furrow_hw_io::motor::odrive::protocol::{Request, ProtocolError};
    /// assert_eq!(Request::parse("v 0 1.5 0"),
    ///            Ok((Request::Velocity { axis: 0, turns_per_s: 1.5, torque_ff: 0.0 }, false)));
    /// assert_eq!(Request::parse("v 0 nan 0"), Err(ProtocolError::BadField));
    /// assert_eq!(Request::parse("x"), Err(ProtocolError::UnknownCommand));
    /// ```
    pub fn parse(line: &str) -> Result<(Request, bool), ProtocolError> {
        let (text, has_cs) = split_checksum(line)?;
        // A `;` starts a comment (GCode style).
        let text = text.split(';').next().unwrap_or("");
        let mut w = text.split_ascii_whitespace();
        let cmd = w.next().ok_or(ProtocolError::Empty)?;
        let req = match cmd {
            "v" => {
                let axis = axis(w.next())?;
                let turns_per_s = finite(w.next().ok_or(ProtocolError::BadField)?)?;
                let torque_ff = match w.next() {
                    Some(t) => finite(t)?,
                    None => 0.0,
                };
                Request::Velocity {
                    axis,
                    turns_per_s,
                    torque_ff,
                }
            }
            "f" => Request::Feedback {
                axis: axis(w.next())?,
            },
            "u" => Request::FeedWatchdog {
                axis: axis(w.next())?,
            },
            "r" => Request::Read(
                w.next()
                    .and_then(Property::new)
                    .ok_or(ProtocolError::BadField)?,
            ),
            "w" => {
                let p = w
                    .next()
                    .and_then(Property::new)
                    .ok_or(ProtocolError::BadField)?;
                let v = finite(w.next().ok_or(ProtocolError::BadField)?)?;
                Request::Write(p, v)
            }
            "sc" => Request::ClearErrors,
            _ => return Err(ProtocolError::UnknownCommand),
        };
        if w.next().is_some() {
            return Err(ProtocolError::ExtraField);
        }
        Ok((req, has_cs))
    }
}

/// Feedback of one axis (`f` reply).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feedback {
    /// Position (motor turns).
    pub pos_turns: f64,
    /// Velocity (motor turns per second).
    pub vel_turns_per_s: f64,
}

/// Strips and verifies the checksum of a reply (`require_checksum`: it must be there) and
/// recognises the device's error messages.
fn reply_text(line: &str, require_checksum: bool) -> Result<&str, ProtocolError> {
    let (text, has_cs) = split_checksum(line.trim())?;
    let text = text.trim();
    // Error messages first: a device may send them without a checksum (a request it could
    // not parse has no checksum it could echo).
    if text.starts_with("invalid") || text.starts_with("unknown") {
        return Err(ProtocolError::DeviceError);
    }
    if require_checksum && !has_cs {
        return Err(ProtocolError::NoChecksum);
    }
    if text.is_empty() {
        return Err(ProtocolError::Empty);
    }
    Ok(text)
}

/// Parses an `f` reply, `<pos> <vel>`.
///
/// ```
/// use furrow_hw_io::motor::odrive::protocol::{parse_feedback, Feedback, ProtocolError};
/// assert_eq!(parse_feedback("12.5 -0.25\r", false),
///            Ok(Feedback { pos_turns: 12.5, vel_turns_per_s: -0.25 }));
/// assert_eq!(parse_feedback("12.5", false), Err(ProtocolError::BadField));
/// assert_eq!(parse_feedback("invalid command format", false), Err(ProtocolError::DeviceError));
/// assert_eq!(parse_feedback("1 2", true), Err(ProtocolError::NoChecksum));
/// ```
pub fn parse_feedback(line: &str, require_checksum: bool) -> Result<Feedback, ProtocolError> {
    let text = reply_text(line, require_checksum)?;
    let mut w = text.split_ascii_whitespace();
    let pos = finite(w.next().ok_or(ProtocolError::BadField)?)?;
    let vel = finite(w.next().ok_or(ProtocolError::BadField)?)?;
    if w.next().is_some() {
        return Err(ProtocolError::ExtraField);
    }
    Ok(Feedback {
        pos_turns: pos,
        vel_turns_per_s: vel,
    })
}

/// Parses an `r` reply holding one number (`vbus_voltage` → `24.1`, `axis0.error` → `0`).
///
/// ```
/// use furrow_hw_io::motor::odrive::protocol::parse_value;
/// assert_eq!(parse_value("24.125*30", true), Ok(24.125));
/// ```
pub fn parse_value(line: &str, require_checksum: bool) -> Result<f64, ProtocolError> {
    let text = reply_text(line, require_checksum)?;
    let mut w = text.split_ascii_whitespace();
    let v = finite(w.next().ok_or(ProtocolError::BadField)?)?;
    if w.next().is_some() {
        return Err(ProtocolError::ExtraField);
    }
    Ok(v)
}

/// Appends a reply line as the firmware sends it: `text`, `*cs` if the request had one, `\r\n`.
///
/// ```
/// let mut s = String::new();
/// furrow_hw_io::motor::odrive::protocol::encode_reply("24.125", true, &mut s);
/// assert_eq!(s, "24.125*30\r\n");
/// ```
pub fn encode_reply(text: &str, with_checksum: bool, out: &mut String) {
    out.push_str(text);
    if with_checksum {
        let _ = write!(out, "*{}", checksum(text.as_bytes()));
    }
    out.push_str("\r\n");
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn every_request_round_trips_with_and_without_checksum() {
        let p = Property::new("axis1.requested_state").unwrap();
        let reqs = [
            Request::Velocity {
                axis: 0,
                turns_per_s: 3.25,
                torque_ff: -0.5,
            },
            Request::Feedback { axis: 1 },
            Request::FeedWatchdog { axis: 0 },
            Request::Read(Property::new("vbus_voltage").unwrap()),
            Request::Write(p, 8.0),
            Request::Write(
                Property::new("axis0.config.watchdog_timeout").unwrap(),
                0.25,
            ),
            Request::ClearErrors,
        ];
        for cs in [false, true] {
            for r in reqs {
                let mut s = String::new();
                r.encode(cs, &mut s);
                assert!(s.ends_with('\n'));
                let back = Request::parse(s.trim_end());
                assert_eq!(back, Ok((r, cs)), "{s:?}");
            }
        }
    }

    #[test]
    fn corrupted_checksummed_reply_is_detected() {
        let mut s = String::new();
        encode_reply("1.500000 -0.250000", true, &mut s);
        assert!(parse_feedback(s.trim_end(), true).is_ok());
        // Flip one digit: the XOR changes, so the reply is rejected, not misread.
        let bad = s.replacen("1.5", "7.5", 1);
        assert_eq!(
            parse_feedback(bad.trim_end(), true),
            Err(ProtocolError::BadChecksum)
        );
    }

    #[test]
    fn malformed_requests() {
        for l in [
            "", "   ", "v", "v 0", "v 300 1", "v x 1", "f", "f 0 1", "r", "r a*b", "w p",
            "w p inf", "zz",
        ] {
            assert!(Request::parse(l).is_err(), "{l:?}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 20_000, ..ProptestConfig::default() })]
        /// Whatever a device sends, the reply parsers return (Ok or Err), never panic; and an
        /// Ok is always finite numbers.
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            let s = String::from_utf8_lossy(&bytes);
            for cs in [false, true] {
                if let Ok(f) = parse_feedback(&s, cs) {
                    prop_assert!(f.pos_turns.is_finite() && f.vel_turns_per_s.is_finite());
                }
                if let Ok(v) = parse_value(&s, cs) {
                    prop_assert!(v.is_finite());
                }
            }
            let _ = Request::parse(&s);
            let _ = split_checksum(&s);
        }

        /// Printable ASCII near the grammar (digits, spaces, signs, `*`): exercises the paths
        /// random bytes rarely reach.
        #[test]
        fn near_grammar_never_panics(s in "[-0-9 .*eEnaifrvwu]{0,40}") {
            let _ = parse_feedback(&s, false);
            let _ = parse_feedback(&s, true);
            let _ = Request::parse(&s);
        }
    }
}
