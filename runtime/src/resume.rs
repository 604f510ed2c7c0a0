//! The pose a restarted estimator resumes from, as the launcher hands it over on the command
//! line (`--resume-pose`): the fields of the last [`PoseMsg`] its predecessor published.

use furrow_control::msg::PoseMsg;

use crate::error::{Error, Result};

/// `seq,valid_ns,x,y,theta,fix_age_s,slip_left,slip_right,side_slip_gain`; floats in Rust's
/// shortest round-trip form, so the pose crosses bit for bit.
pub fn encode(p: &PoseMsg) -> String {
    format!(
        "{},{},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
        p.seq,
        p.valid_ns,
        p.x,
        p.y,
        p.theta,
        p.fix_age_s,
        p.slip_left,
        p.slip_right,
        p.side_slip_gain
    )
}

/// The pose of [`encode`]; an error names the field that does not parse.
pub fn decode(s: &str) -> Result<PoseMsg> {
    let f: Vec<&str> = s.split(',').collect();
    let bad = |what: &str| {
        Error::Run(format!(
            "--resume-pose: {what} in '{s}' (expected seq,valid_ns,x,y,theta,fix_age_s,\
             slip_left,slip_right,side_slip_gain)"
        ))
    };
    if f.len() != 9 {
        return Err(bad(&format!("{} fields", f.len())));
    }
    let int = |i: usize, name: &str| {
        f[i].parse::<u64>()
            .map_err(|_| bad(&format!("{name} is not an integer")))
    };
    let num = |i: usize, name: &str| {
        f[i].parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| bad(&format!("{name} is not a finite number")))
    };
    Ok(PoseMsg {
        seq: int(0, "seq")?,
        valid_ns: int(1, "valid_ns")?,
        x: num(2, "x")?,
        y: num(3, "y")?,
        theta: num(4, "theta")?,
        fix_age_s: num(5, "fix_age_s")?,
        slip_left: num(6, "slip_left")?,
        slip_right: num(7, "slip_right")?,
        side_slip_gain: num(8, "side_slip_gain")?,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pose_crosses_the_command_line_bit_for_bit() {
        let p = PoseMsg {
            seq: 812,
            valid_ns: 1_700_000_008_120_000_000,
            x: 7.1 + 1e-15,
            y: -0.1,
            theta: std::f64::consts::FRAC_PI_3,
            fix_age_s: 0.13,
            slip_left: 0.051,
            slip_right: 0.049,
            side_slip_gain: 0.002,
            ..Default::default()
        };
        assert_eq!(decode(&encode(&p)).unwrap(), p);
        let e = decode("1,2,3").unwrap_err().to_string();
        assert!(e.contains("3 fields"), "{e}");
        let e = decode("1,2,x,0,0,0,0,0,0").unwrap_err().to_string();
        assert!(e.contains("x is not a finite number"), "{e}");
        let e = decode("1,2,NaN,0,0,0,0,0,0").unwrap_err().to_string();
        assert!(e.contains("x is not a finite number"), "{e}");
    }
}
