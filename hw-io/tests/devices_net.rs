//! NMEA over TCP and UDP (receivers' Ethernet/Wi-Fi outputs, NTRIP relays), through real
//! sockets on the loopback interface: sentences split across packets and mixed with garbage
//! get through, and a TCP server that drops the connection is reconnected and counted.

use furrow_hw_io::nmea::writer::write_gga;
use furrow_hw_io::nmea::{FixQuality, Gga, Sentence, UtcTime};
use furrow_hw_io::serial::{Backoff, NmeaInput, TcpConnector, UdpConnector};
use std::io::Write;
use std::net::{TcpListener, UdpSocket};
use std::time::{Duration, Instant};

fn gga(second: u8) -> String {
    let mut s = String::new();
    write_gga(
        &Gga {
            talker: *b"GN",
            time: Some(UtcTime {
                hour: 12,
                minute: 0,
                second,
                nanos: 0,
            }),
            lat_deg: Some(32.02),
            lon_deg: Some(118.85),
            quality: Some(FixQuality::RtkFixed),
            satellites: Some(20),
            hdop: Some(0.5),
            altitude_msl_m: Some(10.0),
            geoid_separation_m: Some(0.0),
            dgps_age_s: None,
            dgps_station: None,
        },
        &mut s,
    );
    s
}

fn seconds(sentences: &[Sentence]) -> Vec<u8> {
    sentences
        .iter()
        .filter_map(|s| match s {
            Sentence::Gga(g) => g.time.map(|t| t.second),
            _ => None,
        })
        .collect()
}

fn read_until(
    input: &mut NmeaInput<impl furrow_hw_io::serial::Connector>,
    want: usize,
) -> Vec<Sentence> {
    let mut out = Vec::new();
    let until = Instant::now() + Duration::from_secs(20);
    while out.len() < want && Instant::now() < until {
        input.poll(Duration::from_millis(50), |s| out.push(s));
    }
    out
}

#[test]
fn tcp_stream_split_and_garbage_then_reconnect() {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    let server = std::thread::spawn(move || {
        // First connection: garbage, then sentences 0..5 cut into 7-byte packets, then close.
        let (mut c, _) = listener.accept().unwrap();
        let mut bytes = b"\x00\xff$GARB\r\n".to_vec();
        for s in 0..5 {
            bytes.extend_from_slice(gga(s).as_bytes());
        }
        for chunk in bytes.chunks(7) {
            c.write_all(chunk).unwrap();
            c.flush().unwrap();
            std::thread::sleep(Duration::from_millis(2));
        }
        std::thread::sleep(Duration::from_millis(100));
        drop(c);
        // Second connection (the client reconnects): sentences 5..8.
        let (mut c, _) = listener.accept().unwrap();
        for s in 5..8 {
            c.write_all(gga(s).as_bytes()).unwrap();
        }
        std::thread::sleep(Duration::from_millis(500));
    });
    let mut input = NmeaInput::new(
        TcpConnector {
            address: addr,
            connect_timeout: Duration::from_secs(1),
        },
        Backoff::new(Duration::from_millis(20), 2.0, Duration::from_millis(200)).unwrap(),
    );
    let got = read_until(&mut input, 8);
    server.join().unwrap();
    assert_eq!(seconds(&got), (0..8).collect::<Vec<u8>>());
    let st = input.link_status();
    assert_eq!(st.counters.disconnects, 1, "{st:?}");
    assert_eq!(st.counters.reopens, 1, "{st:?}");
    // "$GARB" is a line without checksum; the two leading bytes are skipped.
    assert_eq!(input.nmea_counters().no_checksum, 1);
    assert!(st.last_error.unwrap().contains("TCP stream 127.0.0.1:"));
}

#[test]
fn udp_datagrams() {
    // Find a free port, then let the input bind it.
    let port = UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut input = NmeaInput::new(
        UdpConnector {
            bind: format!("127.0.0.1:{port}"),
        },
        Backoff::default(),
    );
    assert!(input.ensure_open(), "{:?}", input.link_status());
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    // One datagram with two sentences, one with a corrupted checksum, one with a third.
    tx.send_to(
        format!("{}{}", gga(1), gga(2)).as_bytes(),
        ("127.0.0.1", port),
    )
    .unwrap();
    tx.send_to(gga(3).replace("*", "*0").as_bytes(), ("127.0.0.1", port))
        .unwrap();
    tx.send_to(gga(4).as_bytes(), ("127.0.0.1", port)).unwrap();
    let got = read_until(&mut input, 3);
    assert_eq!(seconds(&got), [1, 2, 4]);
    assert_eq!(input.nmea_counters().bad_checksum, 1);
}
