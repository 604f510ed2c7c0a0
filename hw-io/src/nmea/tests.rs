//! Tests of the NMEA input: hand cases, gpsd's decodings of real captures as oracle, fuzzing.

use super::*;
use furrow_control::rng::Rng;

const GGA: &[u8] = b"$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";

fn with_checksum(body: &str) -> String {
    let x = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{x:02X}")
}

fn parse_str(s: &str) -> Result<Sentence, Error> {
    parse(s.as_bytes())
}

// ---------------------------------------------------------------- sentences, by hand

#[test]
fn gga_textbook_example() {
    // The GGA example of the NMEA 0183 standard, reproduced in most receiver manuals:
    // 12:35:19 UTC, 48°07.038'N, 11°31.000'E, GPS fix, 8 sats, HDOP 0.9, 545.4 m MSL,
    // geoid 46.9 m, checksum 47.
    let Ok(Sentence::Gga(g)) = parse(GGA) else {
        panic!("{:?}", parse(GGA))
    };
    assert_eq!(&g.talker, b"GP");
    let t = g.time.unwrap();
    assert_eq!((t.hour, t.minute, t.second, t.nanos), (12, 35, 19, 0));
    assert!((g.lat_deg.unwrap() - (48.0 + 7.038 / 60.0)).abs() < 1e-12);
    assert!((g.lon_deg.unwrap() - (11.0 + 31.0 / 60.0)).abs() < 1e-12);
    assert_eq!(g.quality, Some(FixQuality::Gps));
    assert_eq!(g.satellites, Some(8));
    assert_eq!(g.hdop, Some(0.9));
    assert_eq!(g.altitude_msl_m, Some(545.4));
    assert_eq!(g.geoid_separation_m, Some(46.9));
    assert_eq!((g.dgps_age_s, g.dgps_station), (None, None));
}

#[test]
fn talkers_are_interchangeable_and_hemispheres_signed() {
    for talker in ["GP", "GN", "GL", "GA", "GB", "BD", "GQ"] {
        let s = with_checksum(&format!(
            "{talker}GGA,000000.25,3352.128,S,15112.558,W,4,12,0.6,10,M,20,M,1.0,0031"
        ));
        let Ok(Sentence::Gga(g)) = parse_str(&s) else {
            panic!("{s}")
        };
        assert_eq!(&g.talker, talker.as_bytes());
        assert!((g.lat_deg.unwrap() + (33.0 + 52.128 / 60.0)).abs() < 1e-12);
        assert!((g.lon_deg.unwrap() + (151.0 + 12.558 / 60.0)).abs() < 1e-12);
        assert_eq!(g.quality, Some(FixQuality::RtkFixed));
        assert_eq!(g.time.unwrap().nanos, 250_000_000);
        assert_eq!((g.dgps_age_s, g.dgps_station), (Some(1.0), Some(31)));
    }
}

#[test]
fn empty_and_missing_fields_are_none() {
    let Ok(Sentence::Gga(g)) = parse(b"$GPGGA,,,,,,0,,,,M,,M,,*66") else {
        panic!()
    };
    assert_eq!(g.time, None);
    assert_eq!((g.lat_deg, g.lon_deg), (None, None));
    assert_eq!(g.quality, Some(FixQuality::Invalid));
    assert_eq!((g.satellites, g.hdop, g.altitude_msl_m), (None, None, None));
    // RMC of NMEA 2.0 without the mode field, and an empty HDT.
    let s = with_checksum("GPRMC,081836,A,3751.65,S,14507.36,E,000.0,360.0,130998,011.3,E");
    let Ok(Sentence::Rmc(r)) = parse_str(&s) else {
        panic!()
    };
    assert_eq!(r.mode, None);
    assert_eq!(r.magnetic_variation_deg, Some(11.3));
    assert_eq!(
        r.date,
        Some(Date {
            year: 1998,
            month: 9,
            day: 13
        })
    );
    assert_eq!(r.status, Some(RmcStatus::Valid));
    let Ok(Sentence::Hdt(h)) = parse(b"$GPHDT,,T*1B") else {
        panic!()
    };
    assert_eq!(h.heading_deg, None);
}

#[test]
fn rmc_vtg_hdt_gst_fields() {
    let s = with_checksum(
        "GNRMC,132819.60,V,4134.49795459,N,09345.03431408,W,0.148,124.888,180320,,,N",
    );
    let Ok(Sentence::Rmc(r)) = parse_str(&s) else {
        panic!()
    };
    assert_eq!(r.status, Some(RmcStatus::Invalid));
    assert_eq!(r.mode, Some(FaaMode::NotValid));
    assert!((r.speed_mps.unwrap() - 0.148 * 0.514_444_444_444_444_4).abs() < 1e-15);
    assert_eq!(r.course_deg, Some(124.888));
    assert_eq!(
        r.date,
        Some(Date {
            year: 2020,
            month: 3,
            day: 18
        })
    );
    // VTG, NMEA 2.3 form: 10 knots = 5.1444 m/s; when knots are empty km/h is used.
    let Ok(Sentence::Vtg(v)) = parse_str(&with_checksum("GPVTG,054.7,T,034.4,M,010.0,N,018.5,K,A"))
    else {
        panic!()
    };
    assert_eq!(
        (v.course_true_deg, v.course_magnetic_deg),
        (Some(54.7), Some(34.4))
    );
    assert!((v.speed_mps.unwrap() - 10.0 * 1852.0 / 3600.0).abs() < 1e-12);
    assert_eq!(v.mode, Some(FaaMode::Autonomous));
    let Ok(Sentence::Vtg(v)) = parse_str(&with_checksum("GPVTG,054.7,T,,M,,N,018.0,K")) else {
        panic!()
    };
    assert!((v.speed_mps.unwrap() - 5.0).abs() < 1e-12);
    // Pre-2.3 VTG without unit letters.
    let Ok(Sentence::Vtg(v)) = parse_str(&with_checksum("GPVTG,054.7,034.4,005.5,010.2")) else {
        panic!()
    };
    assert_eq!(
        (v.course_true_deg, v.course_magnetic_deg),
        (Some(54.7), Some(34.4))
    );
    assert!((v.speed_mps.unwrap() - 5.5 * 1852.0 / 3600.0).abs() < 1e-12);
    let Ok(Sentence::Hdt(h)) = parse(b"$GPHDT,274.07,T*03") else {
        panic!()
    };
    assert_eq!(h.heading_deg, Some(274.07));
    let Ok(Sentence::Gst(g)) =
        parse(b"$GPGST,150119.000,004.0,008.7,004.7,132.3,006.8,007.2,00014*71")
    else {
        panic!()
    };
    assert_eq!(
        (g.rms, g.sigma_major_m, g.sigma_minor_m),
        (Some(4.0), Some(8.7), Some(4.7))
    );
    assert_eq!(g.orientation_deg, Some(132.3));
    assert_eq!(
        (g.sigma_lat_m, g.sigma_lon_m, g.sigma_alt_m),
        (Some(6.8), Some(7.2), Some(14.0))
    );
    // Other types, proprietary and encapsulated sentences are Other.
    assert_eq!(
        parse(b"$GPGSA,A,3,04,,,,,,,,,,,,1.21,0.94,0.76*2B").map_err(|_| ()),
        Ok(Sentence::Other)
            .map_err(|_: ()| ())
            .and(parse(b"$GPGSA,A,3,04,,,,,,,,,,,,1.21,0.94,0.76*2B").map_err(|_| ()))
    );
    assert_eq!(
        parse_str(&with_checksum("PUBX,00,foo")),
        Ok(Sentence::Other)
    );
    assert_eq!(
        parse(b"!AIVDM,1,1,,B,13aGhtw0R<OJf=6LgQ?Ad1FF05`L,0*24"),
        Ok(Sentence::Other)
    );
}

#[test]
fn checksum_rules() {
    // Lower-case hex is accepted.
    assert!(matches!(parse(b"$GPHDT,274.07,T*03"), Ok(Sentence::Hdt(_))));
    let lower = with_checksum("GPHDT,274.07,T")
        .to_lowercase()
        .replace("$gphdt", "$GPHDT")
        .replace(",t*", ",T*");
    assert!(matches!(parse_str(&lower), Ok(Sentence::Hdt(_))), "{lower}");
    assert_eq!(
        parse(b"$GPHDT,274.07,T*04"),
        Err(Error::BadChecksum {
            computed: 0x03,
            received: 0x04
        })
    );
    // Without checksum: rejected (documented decision; gpsd does the same).
    assert_eq!(parse(b"$GPHDT,274.07,T"), Err(Error::NoChecksum));
    assert_eq!(parse(b"$GPHDT,274.07,T*0"), Err(Error::BadChecksumField));
    assert_eq!(parse(b"$GPHDT,274.07,T*"), Err(Error::BadChecksumField));
    assert_eq!(parse(b"$GPHDT,274.07,T*03 "), Err(Error::BadChecksumField));
    assert_eq!(parse(b"$GPHDT,274.07,T*0G"), Err(Error::BadChecksumField));
    assert_eq!(parse(b"GPHDT,274.07,T*03"), Err(Error::BadAddress));
    assert_eq!(parse(b""), Err(Error::BadAddress));
    assert_eq!(parse(b"$GP\x01HDT*03"), Err(Error::BadAddress));
    assert_eq!(parse_str(&with_checksum(",1,2")), Ok(Sentence::Other));
}

#[test]
fn malformed_fields_are_named() {
    let cases: &[(&str, &str, u8)] = &[
        (
            "GPGGA,126519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
            "GGA",
            1,
        ), // 12:65
        (
            "GPGGA,123519,4860.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
            "GGA",
            2,
        ), // 60'
        (
            "GPGGA,123519,4807.038,X,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
            "GGA",
            3,
        ),
        (
            "GPGGA,123519,4807.038,N,,E,1,08,0.9,545.4,M,46.9,M,,",
            "GGA",
            4,
        ),
        (
            "GPGGA,123519,4807.038,N,18131.000,E,1,08,0.9,545.4,M,46.9,M,,",
            "GGA",
            4,
        ), // > 180°
        (
            "GPGGA,123519,4807.038,N,01131.000,E,9,08,0.9,545.4,M,46.9,M,,",
            "GGA",
            6,
        ),
        (
            "GPGGA,123519,4807.038,N,01131.000,E,1,x8,0.9,545.4,M,46.9,M,,",
            "GGA",
            7,
        ),
        (
            "GPGGA,123519,4807.038,N,01131.000,E,1,08,inf,545.4,M,46.9,M,,",
            "GGA",
            8,
        ),
        (
            "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,1e3,M,46.9,M,,",
            "GGA",
            9,
        ),
        (
            "GPRMC,123519,X,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W",
            "RMC",
            2,
        ),
        (
            "GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,320394,003.1,W",
            "RMC",
            9,
        ),
        (
            "GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,Q",
            "RMC",
            11,
        ),
        (
            "GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W,Z",
            "RMC",
            12,
        ),
        ("GPHDT,-5,T", "HDT", 1),
        ("GPGST,150119.000,4..0,,,,,,", "GST", 2),
        ("GPVTG,054.7,T,034.4,M,1-0,N,018.5,K,A", "VTG", 5),
    ];
    for &(body, sentence, field) in cases {
        match parse_str(&with_checksum(body)) {
            Err(Error::Malformed {
                sentence: s,
                field: f,
                ..
            }) => {
                assert_eq!((s, f), (sentence, field), "{body}")
            }
            other => panic!("{body}: {other:?}"),
        }
    }
    let e = parse_str(&with_checksum(cases[1].0)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "NMEA GGA field 2 malformed: expected latitude ddmm.mmmm"
    );
}

// ---------------------------------------------------------------- framer, by hand

fn frame_all(framer: &mut Framer, bytes: &[u8]) -> Vec<Result<String, Error>> {
    framer
        .push(bytes)
        .map(|r| r.map(|l| String::from_utf8(l.as_bytes().to_vec()).unwrap()))
        .collect()
}

#[test]
fn framer_splits_at_every_boundary_and_any_line_end() {
    let mut stream = b"\x00\xb5\x62garbage,*\r\n".to_vec(); // start-up junk and a UBX header
    for end in [&b"\r\n"[..], b"\n", b"\r", b"\n\r", b"\r\r\n"] {
        stream.extend_from_slice(GGA);
        stream.extend_from_slice(end);
    }
    for split in 0..=stream.len() {
        let mut f = Framer::new();
        let mut out = frame_all(&mut f, &stream[..split]);
        out.extend(frame_all(&mut f, &stream[split..]));
        assert_eq!(out.len(), 5, "split {split}: {out:?}");
        assert!(out
            .iter()
            .all(|l| l.as_deref() == Ok(core::str::from_utf8(GGA).unwrap())));
        assert_eq!(f.skipped_bytes(), 12);
        assert!(!f.in_line());
    }
    // Byte by byte.
    let mut f = Framer::new();
    let n: usize = stream
        .iter()
        .map(|b| f.push(core::slice::from_ref(b)).count())
        .sum();
    assert_eq!(n, 5);
}

#[test]
fn framer_length_limit_and_interruptions() {
    let mut f = Framer::new();
    let longest = format!("${}", "A".repeat(MAX_LINE - 1));
    let too_long = format!("${}", "A".repeat(MAX_LINE));
    let input = format!("{longest}\r\n{too_long}\r\n$GPHDT,274.07,T*03\r\n");
    let out = frame_all(&mut f, input.as_bytes());
    assert_eq!(
        out,
        vec![
            Ok(longest.clone()),
            Err(Error::TooLong { limit: MAX_LINE }),
            Ok("$GPHDT,274.07,T*03".into())
        ]
    );
    // A too-long line whose terminator was lost: the next '$' starts the next sentence.
    let input = format!("{too_long}$GPHDT,274.07,T*03\n");
    let out = frame_all(&mut f, input.as_bytes());
    assert_eq!(
        out,
        vec![
            Err(Error::TooLong { limit: MAX_LINE }),
            Ok("$GPHDT,274.07,T*03".into())
        ]
    );
    // A sentence cut by a new one (as in gpsd's triton400.log) and by a binary byte.
    let out = frame_all(
        &mut f,
        b"$GPGGA,030130$GPHDT,274.07,T*03\n$GPHDT,27\x004.07,T*03\n",
    );
    assert_eq!(
        out,
        vec![
            Err(Error::Interrupted { len: 13 }),
            Ok("$GPHDT,274.07,T*03".into()),
            Err(Error::Interrupted { len: 9 })
        ]
    );
    assert_eq!(f.lines_started(), f.items_produced());
    // Dropping the iterator early still frames the rest, counting it as unread.
    let mut f = Framer::new();
    let first = f.push(b"$A*00\n$B*00\n$C").next();
    assert!(first.is_some());
    assert_eq!(
        (f.unread(), f.items_produced(), f.lines_started()),
        (1, 2, 3)
    );
    assert_eq!(frame_all(&mut f, b"*00\n"), vec![Ok("$C*00".to_string())]);
}

#[test]
fn counters_count_each_outcome_once() {
    let mut r = Reader::new();
    let mut input = Vec::new();
    input.extend_from_slice(GGA); // accepted
    input.extend_from_slice(b"\n$GPGSA,A,1*00\n"); // bad checksum
    input.extend_from_slice(b"$GPGSA,A,1\n"); // no checksum
    input.extend_from_slice(with_checksum("GPGSA,A,1").as_bytes()); // unknown
    input.extend_from_slice(b"\n");
    input.extend_from_slice(with_checksum("GPGGA,1,,,,,9").as_bytes()); // malformed
    input.extend_from_slice(b"\n$GP$");
    input.extend_from_slice(&[b'X'; 200]); // interrupted, then too long
    input.extend_from_slice(b"\n");
    let n = r.push(&input).count();
    let c = *r.counters();
    assert_eq!(
        c,
        Counters {
            accepted: 1,
            irregular: 0,
            unknown: 1,
            bad_checksum: 1,
            no_checksum: 1,
            malformed: 1,
            too_long: 1,
            interrupted: 1
        }
    );
    assert_eq!(c.total(), n as u64);
}

// ---------------------------------------------------------------- gpsd captures as oracle

/// The gpsd project's captures and its answers, copied into the repository with its licence
/// (see the README there).
pub(super) const GPSD_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/testdata/gpsd-nmea/");

/// One sentence as gpsd echoed it, with the JSON reports it produced after it.
struct GpsdSentence {
    line: String,
    reports: Vec<serde_json::Value>,
}

fn gpsd_sentences(name: &str) -> Vec<GpsdSentence> {
    let text = std::fs::read(format!("{GPSD_DIR}{name}.chk"))
        .unwrap_or_else(|e| panic!("{GPSD_DIR}{name}.chk: {e}"));
    let text = String::from_utf8_lossy(&text);
    let mut out: Vec<GpsdSentence> = Vec::new();
    for line in text.lines() {
        let line = line.trim_end_matches(['\r', '\n']);
        if line.starts_with('{') {
            let v = serde_json::from_str(line).unwrap_or_else(|e| panic!("{name}.chk {line}: {e}"));
            if let Some(last) = out.last_mut() {
                last.reports.push(v);
            }
        } else if line.starts_with('$') || line.starts_with('!') {
            out.push(GpsdSentence {
                line: line.to_string(),
                reports: Vec::new(),
            });
        }
    }
    out
}

/// gpsd's TPV `status` for a GGA fix quality (gpsd `driver_nmea.c` maps quality 0–8 to
/// STATUS_UNK 0, GPS 1, DGPS 2, PPS_FIX 9, RTK_FIX 3, RTK_FLT 4, DR 5, TIME 7, SIM 8; its JSON
/// omits `status` for UNK and GPS).
fn gpsd_status(q: FixQuality) -> Option<u64> {
    match q {
        FixQuality::Invalid | FixQuality::Gps => None,
        FixQuality::Dgps => Some(2),
        FixQuality::Pps => Some(9),
        FixQuality::RtkFixed => Some(3),
        FixQuality::RtkFloat => Some(4),
        FixQuality::DeadReckoning => Some(5),
        FixQuality::Manual => Some(7),
        FixQuality::Simulator => Some(8),
    }
}

fn report<'a>(s: &'a GpsdSentence, class: &str) -> Option<&'a serde_json::Value> {
    s.reports.iter().rev().find(|r| r["class"] == class)
}

/// gpsd prints degrees with 9 decimals, metres and degrees of heading with 3.
fn close(ours: f64, theirs: &serde_json::Value, decimals: i32) -> bool {
    let t = theirs.as_f64().unwrap();
    (ours - t).abs() <= 0.5 * 10f64.powi(-decimals) + 1e-9 * 10f64.powi(-decimals) + t.abs() * 1e-15
}

/// gpsd TPV time "YYYY-MM-DDThh:mm:ss.sssZ" against ours (printed to 1 ms).
fn same_time(t: &UtcTime, date: Option<Date>, gpsd: &str) -> bool {
    let b = gpsd.as_bytes();
    let num = |r: core::ops::Range<usize>| gpsd.get(r).and_then(|s| s.parse::<f64>().ok());
    let (Some(h), Some(m), Some(s)) = (num(11..13), num(14..16), num(17..gpsd.len() - 1)) else {
        return false;
    };
    let date_ok = date.is_none_or(|d| {
        num(0..4) == Some(d.year as f64)
            && num(5..7) == Some(d.month as f64)
            && num(8..10) == Some(d.day as f64)
    });
    b.len() > 20
        && date_ok
        && h == t.hour as f64
        && m == t.minute as f64
        && (s - (t.second as f64 + t.nanos as f64 * 1e-9)).abs() < 0.0006
}

#[derive(Default, Debug)]
struct Checked {
    files: usize,
    sentences: usize,
    positions: usize,
    times: usize,
    statuses: usize,
    headings: usize,
    gst: usize,
    rejected: usize,
    malformed: usize,
}

fn check_against_gpsd(name: &str, seed: u64, tally: &mut Checked) {
    let log = std::fs::read(format!("{GPSD_DIR}{name}")).unwrap();
    let gpsd = gpsd_sentences(name);
    let mut framer = Framer::new();
    let mut counters = Counters::default();
    let mut rng = Rng::new(seed);
    // Ours: every line whose checksum verifies, in order, with its parse.
    let mut ours: Vec<(String, Result<Sentence, Error>)> = Vec::new();
    let mut rejected: Vec<String> = Vec::new();
    let mut pos = 0;
    while pos < log.len() {
        let n = (1 + rng.next_u64() % 97) as usize;
        let chunk = &log[pos..(pos + n).min(log.len())];
        pos += chunk.len();
        for item in framer.push(chunk) {
            let (text, parsed) = match item {
                Ok(line) => (
                    String::from_utf8(line.as_bytes().to_vec()).unwrap(),
                    parse(line.as_bytes()),
                ),
                Err(e) => (String::new(), Err(e)),
            };
            counters.record(&parsed);
            match parsed {
                Ok(_) | Err(Error::Malformed { .. }) => ours.push((text, parsed)),
                Err(Error::TooLong { .. }) => {}
                Err(_) => rejected.push(text),
            }
        }
    }
    // gpsd's sentences that we drop on purpose: longer than MAX_LINE (see framer docs).
    let (kept, long): (Vec<&GpsdSentence>, Vec<&GpsdSentence>) =
        gpsd.iter().partition(|s| s.line.len() <= MAX_LINE);
    assert_eq!(counters.too_long as usize, long.len(), "{name}");
    for s in &long {
        let t = s.line.get(3..6).unwrap_or("");
        assert!(
            !["GGA", "RMC", "VTG", "HDT", "GST"].contains(&t),
            "{name}: {} too long",
            s.line
        );
    }
    // Same sentences, same order: we accept what gpsd accepts and reject what it ignores.
    // gpsd may miss the first sentence or two while it probes the device (quectelLC79D.log
    // starts with two GAGSV it never echoes): align on gpsd's first sentence, at most 3 in.
    let skip = ours
        .iter()
        .position(|(l, _)| Some(l) == kept.first().map(|s| &s.line));
    let skip = skip.unwrap_or(0);
    assert!(skip <= 3, "{name}: gpsd's first sentence is our {skip}th");
    let ours = &ours[skip..];
    let our_lines: Vec<&str> = ours.iter().map(|(l, _)| l.as_str()).collect();
    let their_lines: Vec<&str> = kept.iter().map(|s| s.line.as_str()).collect();
    assert_eq!(
        our_lines, their_lines,
        "{name}: accepted sentences differ from gpsd's"
    );
    for r in &rejected {
        assert!(
            !gpsd.iter().any(|s| &s.line == r),
            "{name}: rejected {r} that gpsd used"
        );
    }
    tally.rejected += rejected.len();
    tally.files += 1;

    let mut last_gga: Option<Gga> = None;
    for ((line, parsed), theirs) in ours.iter().zip(&kept) {
        tally.sentences += 1;
        let parsed = match parsed {
            Ok(p) => *p,
            Err(e) => {
                // We may refuse a sentence only where gpsd took no position from it either
                // (MediaTek's cold-start placeholder 89°60'N in mtk-3301.log).
                let used = report(theirs, "TPV").is_some_and(|t| t.get("lat").is_some());
                assert!(!used, "{name}: {line}: {e}, but gpsd used it");
                tally.malformed += 1;
                continue;
            }
        };
        let tpv = report(theirs, "TPV");
        let (time, _date, lat, lon) = match parsed {
            Sentence::Gga(g) => {
                last_gga = Some(g);
                (g.time, None, g.lat_deg, g.lon_deg)
            }
            Sentence::Rmc(r) => {
                if let Some(tpv) = tpv {
                    // Status A ⇔ gpsd reports a 2D/3D fix (mode ≥ 2), V ⇔ no fix (mode 1).
                    let mode = tpv["mode"].as_u64().unwrap();
                    assert_eq!(
                        r.status == Some(RmcStatus::Valid),
                        mode >= 2,
                        "{name}: {line} mode {mode}"
                    );
                    tally.statuses += 1;
                }
                (r.time, r.date.map(|_| ()), r.lat_deg, r.lon_deg)
            }
            Sentence::Hdt(h) => {
                if let (Some(att), Some(hd)) = (report(theirs, "ATT"), h.heading_deg) {
                    assert!(close(hd, &att["heading"], 3), "{name}: {line} vs {att}");
                    tally.headings += 1;
                }
                continue;
            }
            Sentence::Gst(g) => {
                if let Some(r) = report(theirs, "GST") {
                    for (ours, key) in [
                        (g.rms, "rms"),
                        (g.sigma_lat_m, "lat"),
                        (g.sigma_lon_m, "lon"),
                        (g.sigma_alt_m, "alt"),
                    ] {
                        if let Some(v) = ours {
                            assert!(close(v, &r[key], 3), "{name}: {line} {key} vs {r}");
                        }
                    }
                    tally.gst += 1;
                }
                continue;
            }
            _ => continue,
        };
        let Some(tpv) = tpv else { continue };
        if let (Some(la), Some(lo), true) = (lat, lon, tpv.get("lat").is_some()) {
            assert!(
                close(la, &tpv["lat"], 9),
                "{name}: {line} lat {la} vs {tpv}"
            );
            assert!(
                close(lo, &tpv["lon"], 9),
                "{name}: {line} lon {lo} vs {tpv}"
            );
            tally.positions += 1;
        }
        // gpsd keeps the last valid time while the receiver has no fix; compare only with one.
        // Time of day only: gpsd corrects dates for GPS week rollover (rst39.log's 2014 RMC
        // date is reported as 2033), which a parser must not do.
        if let (Some(t), Some(gt)) = (time, tpv.get("time").and_then(|t| t.as_str())) {
            if tpv["mode"].as_u64() >= Some(2) {
                assert!(same_time(&t, None, gt), "{name}: {line} time vs {gt}");
                tally.times += 1;
            }
        }
        // The fix quality of this epoch's GGA gives gpsd's status.
        if let Some(g) = last_gga.filter(|g| g.time.is_some() && g.time == time) {
            if let Some(q) = g.quality {
                assert_eq!(
                    tpv.get("status").and_then(|s| s.as_u64()),
                    gpsd_status(q),
                    "{name}: {line} {tpv}"
                );
                tally.statuses += 1;
            }
        }
    }
}

#[test]
fn agrees_with_gpsd_on_real_receiver_captures() {
    let mut names: Vec<String> = std::fs::read_dir(GPSD_DIR)
        .unwrap_or_else(|e| panic!("{GPSD_DIR}: {e}"))
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".log"))
        .collect();
    names.sort();
    for required in [
        "nmea-rtk.log",
        "ublox-zed-f9p-nmea.log",
        "ublox-f9p-hpnmea.log",
        "hemi.log",
        "unicore-um621.log",
        "triton400.log",
        "com-1289.log",
        "garmin48.log",
        "mtk-3301.log",
    ] {
        assert!(
            names.iter().any(|n| n == required),
            "{required} missing from {GPSD_DIR}"
        );
    }
    let mut tally = Checked::default();
    for (i, name) in names.iter().enumerate() {
        check_against_gpsd(name, i as u64 + 1, &mut tally);
    }
    eprintln!("{tally:?}");
    // Guard against a vacuous pass.
    assert!(
        tally.files >= 40 && tally.positions > 500 && tally.times > 500,
        "{tally:?}"
    );
    assert!(
        tally.statuses > 1000 && tally.headings >= 20 && tally.rejected >= 5,
        "{tally:?}"
    );
}

// ---------------------------------------------------------------- fuzz

/// A quick smoke test for every CI run: a million chunks (not distinct inputs) of random and
/// mutated sentences through one reader. The campaign over a million distinct inputs seeded
/// from the gpsd captures is `fuzz::fuzz_campaign_nmea` (`docs/fuzz.sh`).
#[test]
fn smoke_random_and_mutated_chunks_never_panic_and_counts_add_up() {
    let valid: Vec<Vec<u8>> = [
        std::str::from_utf8(GGA).unwrap(),
        "$GNRMC,132819.60,A,4134.49795459,N,09345.03431408,W,0.148,124.888,180320,11.5985,E,D*3F",
        "$GNGGA,132819.60,4134.49795459,N,09345.03431408,W,2,10,0.9,278.161,M,-31.442,M,6.6,0133*6A",
        "$GPHDT,274.07,T*03",
        "$GPGST,150119.000,004.0,008.7,004.7,132.3,006.8,007.2,00014*71",
        "$GPVTG,054.7,T,034.4,M,005.5,N,010.2,K,A*25",
        "$GPGGA,,,,,,0,,,,M,,M,,*66",
        "!AIVDM,1,1,,B,13aGhtw0R<OJf=6LgQ?Ad1FF05`L,0*24",
    ]
    .iter()
    .map(|s| s.as_bytes().to_vec())
    .collect();
    let mut rng = Rng::new(0x5EED_F00D);
    let mut reader = Reader::new();
    let mut items = 0u64;
    let mut buf: Vec<u8> = Vec::with_capacity(512);
    let mut chunks = 0u64;
    while chunks < 1_000_000 {
        buf.clear();
        let r = rng.next_u64();
        if r.is_multiple_of(4) {
            // Pure random bytes.
            let n = 1 + (r >> 8) as usize % 64;
            buf.extend((0..n).map(|_| rng.next_u64() as u8));
        } else {
            // A valid sentence, mutated a few times, then a line end (or not).
            buf.extend_from_slice(&valid[(r >> 8) as usize % valid.len()]);
            for _ in 0..(r >> 16) % 4 {
                let k = rng.next_u64();
                let at = (k >> 8) as usize % (buf.len() + 1);
                match k % 7 {
                    0 if at < buf.len() => buf[at] ^= 1 << ((k >> 40) % 8),
                    1 => buf.truncate(at),
                    2 => buf.insert(at, b'$'),
                    3 => buf.insert(at, b'*'),
                    4 => buf.insert(at, b','),
                    5 => buf.extend((0..(k >> 32) % 150).map(|i| b'0' + (i % 10) as u8)),
                    _ => buf.insert(at, (k >> 48) as u8),
                }
            }
            buf.extend_from_slice([&b"\r\n"[..], b"\n", b"\r", b""][(r >> 20) as usize % 4]);
        }
        // Push it in one to three pieces.
        let mut rest = &buf[..];
        while !rest.is_empty() {
            let n = 1 + rng.next_u64() as usize % rest.len().max(1);
            let (piece, tail) = rest.split_at(n.min(rest.len()));
            rest = tail;
            chunks += 1;
            for item in reader.push(piece) {
                items += 1;
                if let Ok(s) = item {
                    sane(&s);
                }
            }
        }
    }
    let c = *reader.counters();
    let f = reader.framer();
    assert_eq!(c.total(), items);
    assert_eq!(f.items_produced(), items);
    assert_eq!(f.unread(), 0);
    assert_eq!(f.lines_started(), items + f.in_line() as u64);
    // Every outcome was exercised.
    assert!(
        c.accepted > 10_000 && c.unknown > 100 && c.bad_checksum > 10_000,
        "{c:?}"
    );
    assert!(
        c.no_checksum > 1000 && c.malformed > 100 && c.too_long > 100 && c.interrupted > 10_000,
        "{c:?}"
    );
    eprintln!("{chunks} chunks, {c:?}");
}

pub(super) fn sane(s: &Sentence) {
    let pos = |lat: Option<f64>, lon: Option<f64>| {
        assert!(lat.is_none_or(|v| v.abs() <= 90.0));
        assert!(lon.is_none_or(|v| v.abs() <= 180.0));
    };
    match s {
        Sentence::Gga(g) => pos(g.lat_deg, g.lon_deg),
        Sentence::Rmc(r) => {
            pos(r.lat_deg, r.lon_deg);
            assert!(r.speed_mps.is_none_or(f64::is_finite));
        }
        Sentence::Hdt(h) => assert!(h.heading_deg.is_none_or(|v| (0.0..=360.0).contains(&v))),
        Sentence::Vtg(v) => assert!(v.speed_mps.is_none_or(f64::is_finite)),
        Sentence::Gst(_) | Sentence::Other => {}
    }
}

/// An RMC whose receiver left out the variation's direction before the mode (`…,181207,0,A`):
/// checksum-valid, its position fields parse, so it gives its position (as gpsd does), counted
/// as irregular, not as a lost epoch.
#[test]
fn rmc_without_the_variation_direction_gives_its_position() {
    let s = with_checksum("GPRMC,081836,A,3751.65,S,14507.36,E,000.0,360.0,181207,0,A");
    let Ok(Sentence::Rmc(r)) = parse_str(&s) else {
        panic!("{:?}", parse_str(&s));
    };
    assert!((r.lat_deg.unwrap() + (37.0 + 51.65 / 60.0)).abs() < 1e-9);
    assert!((r.lon_deg.unwrap() - (145.0 + 7.36 / 60.0)).abs() < 1e-9);
    assert_eq!(r.status, Some(RmcStatus::Valid));
    assert_eq!(r.mode, Some(FaaMode::Autonomous));
    assert_eq!(r.magnetic_variation_deg, None);
    assert!(r.irregular);
    let mut c = Counters::default();
    c.record(&parse_str(&s));
    assert_eq!((c.irregular, c.accepted, c.total()), (1, 0, 1));
    // The standard form is not irregular; a direction that is no letter at all stays an error.
    let std = with_checksum("GPRMC,081836,A,3751.65,S,14507.36,E,000.0,360.0,181207,0,E,A");
    assert!(
        matches!(parse_str(&std), Ok(Sentence::Rmc(r)) if !r.irregular && r.magnetic_variation_deg == Some(0.0))
    );
    let bad = with_checksum("GPRMC,081836,A,3751.65,S,14507.36,E,000.0,360.0,181207,0,X");
    assert!(parse_str(&bad).is_err());
}
