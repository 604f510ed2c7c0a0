//! `furrow bench ipc`: round trip of the real [`PoseMsg`] between two processes, per transport.
//!
//! This process sends a pose and waits for the echo from a peer (`furrow bench peer`, a child
//! started afresh for every round of every contender). Contenders run in rounds, each round
//! rotating which goes first, so machine drift (frequency scaling, other load, a noisy
//! neighbour VM) hits all alike; every round starts with a warm-up that is not recorded.
//!
//! Sockets carry the pose as 124 little-endian bytes (what a user of a socket would have to
//! serialise); iceoryx2 carries the `#[repr(C)]` struct itself.

use crate::error::{bail, Context, Result};
use serde_json::json;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream, UdpSocket};
use std::os::unix::net::{UnixDatagram, UnixListener, UnixStream};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use furrow_control::msg::PoseMsg;
use furrow_runtime::ipc::{cleanup_dead_nodes, remove_prefix_files, Bus, Receiver, Sender};
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use super::stats::Stats;
use super::table::{us, Table};
use super::{Report, Target};

/// `seq` of the message that ends a peer.
const STOP: u64 = u64::MAX;
/// A reply later than this is an error, not a sample.
const REPLY_TIMEOUT: Duration = Duration::from_secs(2);
/// A peer that hears nothing this long gives up (its parent died or hung).
const PEER_IDLE: Duration = Duration::from_secs(10);
/// Rounds each contender's samples are split into.
const ROUNDS: u64 = 10;
/// Default round trips per contender.
pub const DEFAULT_SAMPLES: u64 = 100_000;

/// The transports compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transport {
    /// iceoryx2 publish-subscribe, both sides spinning on `receive`.
    Iox2Poll,
    /// Furrow's channel (`ipc::Bus`): publish-subscribe plus the event the receiver blocks on.
    Iox2Event,
    UdsStream,
    UdsDgram,
    Udp,
    /// TCP with TCP_NODELAY.
    Tcp,
}

/// One contender: a transport, its ends free to run on any CPU or both pinned to one.
///
/// On a VM a blocking receive is fast when the sender wakes it on the sender's own CPU and
/// ~60 µs slower when the other vCPU has to be woken from halt (an IPI through the
/// hypervisor); the scheduler picks one or the other per connection. Pinning both ends to
/// one CPU shows the fast case on purpose; busy-polling needs two CPUs, so it is never pinned.
#[derive(Debug, Clone, Copy)]
struct Contender {
    t: Transport,
    pinned: bool,
}

const fn c(t: Transport, pinned: bool) -> Contender {
    Contender { t, pinned }
}

const ALL: [Contender; 11] = [
    c(Transport::Iox2Poll, false),
    c(Transport::Iox2Event, false),
    c(Transport::UdsStream, false),
    c(Transport::UdsDgram, false),
    c(Transport::Udp, false),
    c(Transport::Tcp, false),
    c(Transport::Iox2Event, true),
    c(Transport::UdsStream, true),
    c(Transport::UdsDgram, true),
    c(Transport::Udp, true),
    c(Transport::Tcp, true),
];

impl Contender {
    fn key(self) -> String {
        format!("{}{}", self.t.key(), if self.pinned { "-1cpu" } else { "" })
    }
    fn label(self) -> String {
        format!(
            "{}{}",
            self.t.label(),
            if self.pinned { ", both on one CPU" } else { "" }
        )
    }
}

/// Pins this process (and the peers it starts, which inherit the mask) to its last CPU;
/// restores the CPU mask it had when dropped.
struct Pin(Option<libc::cpu_set_t>);

impl Pin {
    fn new(on: bool) -> Pin {
        if !on {
            return Pin(None);
        }
        // SAFETY: sched_{get,set}affinity on this process with cpu_set_t values we own.
        unsafe {
            let mut old: libc::cpu_set_t = std::mem::zeroed();
            let size = std::mem::size_of::<libc::cpu_set_t>();
            if libc::sched_getaffinity(0, size, &mut old) != 0 {
                return Pin(None);
            }
            let last = (0..libc::CPU_SETSIZE as usize)
                .rev()
                .find(|&i| libc::CPU_ISSET(i, &old))
                .unwrap_or(0);
            let mut one: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(last, &mut one);
            libc::sched_setaffinity(0, size, &one);
            Pin(Some(old))
        }
    }
}

impl Drop for Pin {
    fn drop(&mut self) {
        if let Some(old) = &self.0 {
            // SAFETY: restores the mask read in `new`.
            unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), old) };
        }
    }
}

impl Transport {
    /// Every transport.
    pub const ALL: [Transport; 6] = [
        Transport::Iox2Poll,
        Transport::Iox2Event,
        Transport::UdsStream,
        Transport::UdsDgram,
        Transport::Udp,
        Transport::Tcp,
    ];

    /// The transport a peer is started with (its [`Transport::key`]).
    pub fn from_key(key: &str) -> Option<Transport> {
        Self::ALL.into_iter().find(|t| t.key() == key)
    }

    /// Its name on the peer's command line and in the JSON.
    pub fn key(self) -> &'static str {
        match self {
            Transport::Iox2Poll => "iox2-poll",
            Transport::Iox2Event => "iox2-event",
            Transport::UdsStream => "uds-stream",
            Transport::UdsDgram => "uds-dgram",
            Transport::Udp => "udp",
            Transport::Tcp => "tcp",
        }
    }
    fn label(self) -> &'static str {
        match self {
            Transport::Iox2Poll => "iceoryx2 busy-poll",
            Transport::Iox2Event => "iceoryx2 event wake-up (Furrow's Bus)",
            Transport::UdsStream => "Unix domain socket, stream",
            Transport::UdsDgram => "Unix domain socket, datagram",
            Transport::Udp => "UDP loopback",
            Transport::Tcp => "TCP loopback, TCP_NODELAY",
        }
    }
    fn is_socket(self) -> bool {
        !matches!(self, Transport::Iox2Poll | Transport::Iox2Event)
    }
}

/// What the hidden `furrow bench peer TRANSPORT --endpoint E [--local L]` echoes on.
#[derive(Debug, Clone)]
pub struct PeerOptions {
    pub transport: Transport,
    /// iceoryx2 prefix, socket path or `host:port`.
    pub endpoint: String,
    /// The peer's own socket path (Unix datagram).
    pub local: Option<String>,
}

const WIRE: usize = 124;

fn encode(p: &PoseMsg) -> [u8; WIRE] {
    let mut b = [0u8; WIRE];
    let words = [p.seq, p.valid_ns, p.publish_ns];
    let floats = [
        p.x,
        p.y,
        p.theta,
        p.v,
        p.omega,
        p.var_x,
        p.var_y,
        p.var_theta,
        p.fix_age_s,
        p.slip_left,
        p.slip_right,
        p.side_slip_gain,
    ];
    for (i, w) in words.iter().enumerate() {
        b[i * 8..i * 8 + 8].copy_from_slice(&w.to_le_bytes());
    }
    for (i, f) in floats.iter().enumerate() {
        b[24 + i * 8..32 + i * 8].copy_from_slice(&f.to_le_bytes());
    }
    b[120..124].copy_from_slice(&p.source.to_le_bytes());
    b
}

fn decode(b: &[u8; WIRE]) -> PoseMsg {
    let u = |i: usize| u64::from_le_bytes(b[i..i + 8].try_into().unwrap_or([0; 8]));
    let f = |i: usize| f64::from_bits(u(i));
    PoseMsg {
        seq: u(0),
        valid_ns: u(8),
        publish_ns: u(16),
        x: f(24),
        y: f(32),
        theta: f(40),
        v: f(48),
        omega: f(56),
        var_x: f(64),
        var_y: f(72),
        var_theta: f(80),
        fix_age_s: f(88),
        slip_left: f(96),
        slip_right: f(104),
        side_slip_gain: f(112),
        source: u32::from_le_bytes(b[120..124].try_into().unwrap_or([0; 4])),
    }
}

fn iox2_config(prefix: &str) -> Result<Config> {
    let mut c = Config::default();
    c.global.prefix = FileName::new(prefix.as_bytes())
        .map_err(|e| crate::error::failed!("bad iceoryx2 prefix {prefix}: {e:?}"))?;
    Ok(c)
}

type RawPub = iceoryx2::port::publisher::Publisher<ipc::Service, PoseMsg, ()>;
type RawSub = iceoryx2::port::subscriber::Subscriber<ipc::Service, PoseMsg, ()>;

/// Plain iceoryx2 publish-subscribe on `bench/<send>` and `bench/<recv>`, default QoS.
fn raw_ports(prefix: &str, send: &str, recv: &str) -> Result<(Node<ipc::Service>, RawPub, RawSub)> {
    let e = |what: &str| {
        let what = what.to_string();
        move |err: &dyn std::fmt::Debug| crate::error::failed!("iceoryx2: cannot {what}: {err:?}")
    };
    let config = iox2_config(prefix)?;
    let node = NodeBuilder::new()
        .config(&config)
        .create::<ipc::Service>()
        .map_err(|x| e("create a node")(&x))?;
    let service = |topic: &str| -> Result<_> {
        let name: ServiceName = format!("bench/{topic}")
            .as_str()
            .try_into()
            .map_err(|x| e("name a service")(&x))?;
        node.service_builder(&name)
            .publish_subscribe::<PoseMsg>()
            .open_or_create()
            .map_err(|x| e("open a service")(&x))
    };
    let tx = service(send)?
        .publisher_builder()
        .create()
        .map_err(|x| e("create a publisher")(&x))?;
    let rx = service(recv)?
        .subscriber_builder()
        .create()
        .map_err(|x| e("create a subscriber")(&x))?;
    Ok((node, tx, rx))
}

/// The measuring side of one transport.
enum Link {
    /// The node and the bus (last fields) are held only to keep the ports alive.
    #[allow(dead_code)]
    Poll(RawPub, RawSub, Node<ipc::Service>),
    /// Boxed: the bus is 8 kB.
    Event(Box<(Sender<PoseMsg>, Receiver<PoseMsg>, Bus)>),
    Stream(Box<dyn ReadWrite>),
    Dgram(Box<dyn Datagram>),
}

trait ReadWrite: Read + Write {}
impl<T: Read + Write> ReadWrite for T {}

trait Datagram {
    fn send(&self, b: &[u8]) -> std::io::Result<usize>;
    fn recv(&self, b: &mut [u8]) -> std::io::Result<usize>;
}
impl Datagram for UdpSocket {
    fn send(&self, b: &[u8]) -> std::io::Result<usize> {
        UdpSocket::send(self, b)
    }
    fn recv(&self, b: &mut [u8]) -> std::io::Result<usize> {
        UdpSocket::recv(self, b)
    }
}
impl Datagram for UnixDatagram {
    fn send(&self, b: &[u8]) -> std::io::Result<usize> {
        UnixDatagram::send(self, b)
    }
    fn recv(&self, b: &mut [u8]) -> std::io::Result<usize> {
        UnixDatagram::recv(self, b)
    }
}

impl Link {
    /// Sends `ping` and returns its echo, skipping stale echoes (of handshake pings);
    /// `Ok(None)` when none came within `timeout`.
    fn round_trip(&mut self, ping: &PoseMsg, timeout: Duration) -> Result<Option<PoseMsg>> {
        let t0 = Instant::now();
        match self {
            Link::Poll(tx, rx, _) => {
                tx.send_copy(*ping)
                    .map_err(|e| crate::error::failed!("iceoryx2 send: {e:?}"))?;
                let mut spins = 0u32;
                loop {
                    if let Some(s) = rx
                        .receive()
                        .map_err(|e| crate::error::failed!("iceoryx2 receive: {e:?}"))?
                    {
                        if s.seq == ping.seq {
                            return Ok(Some(*s));
                        }
                        continue;
                    }
                    spins = spins.wrapping_add(1);
                    if spins.is_multiple_of(1024) && t0.elapsed() > timeout {
                        return Ok(None);
                    }
                }
            }
            Link::Event(e) => {
                let (tx, rx, _) = &**e;
                tx.send(ping)?;
                loop {
                    let left = timeout.saturating_sub(t0.elapsed());
                    // iceoryx2 0.10 turns a timeout under 1 µs into SO_RCVTIMEO {0, 0}, which
                    // blocks forever: never wait that little.
                    if left < Duration::from_micros(1) {
                        return Ok(None);
                    }
                    match rx.wait(left)? {
                        Some(m) if m.seq == ping.seq => return Ok(Some(m)),
                        _ => continue,
                    }
                }
            }
            Link::Stream(s) => {
                s.write_all(&encode(ping)).context("socket write")?;
                let mut b = [0u8; WIRE];
                s.read_exact(&mut b).context("socket read")?;
                Ok(Some(decode(&b)))
            }
            Link::Dgram(s) => {
                s.send(&encode(ping)).context("socket send")?;
                let mut b = [0u8; WIRE];
                loop {
                    let n = s.recv(&mut b).context("socket receive")?;
                    let m = decode(&b);
                    if n == WIRE && m.seq == ping.seq {
                        return Ok(Some(m));
                    }
                }
            }
        }
    }

    fn stop(&mut self) {
        let stop = PoseMsg {
            seq: STOP,
            ..Default::default()
        };
        match self {
            Link::Poll(tx, _, _) => {
                let _ = tx.send_copy(stop);
            }
            Link::Event(e) => {
                let _ = e.0.send(&stop);
            }
            // Closing the stream (drop) is the peer's end of input.
            Link::Stream(_) => {}
            Link::Dgram(s) => {
                let _ = s.send(&encode(&stop));
            }
        }
    }
}

/// A peer process, ended (and reaped) when dropped.
struct Peer(Child);

impl Peer {
    fn spawn(t: Transport, endpoint: &str, local: Option<&str>) -> Result<Peer> {
        let exe = std::env::current_exe().context("cannot find the furrow executable")?;
        let mut c = Command::new(exe);
        c.args(["bench", "peer", t.key(), "--endpoint", endpoint]);
        if let Some(l) = local {
            c.args(["--local", l]);
        }
        c.stdin(Stdio::null()).stdout(Stdio::null());
        // SAFETY: prctl in the forked child before exec; async-signal-safe. A peer must not
        // outlive (and spin beside) a benchmark that was killed.
        unsafe {
            use std::os::unix::process::CommandExt;
            c.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                Ok(())
            });
        }
        Ok(Peer(c.spawn().context("cannot start the benchmark peer")?))
    }

    fn exited(&mut self) -> bool {
        !matches!(self.0.try_wait(), Ok(None))
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let until = Instant::now() + Duration::from_secs(2);
        while Instant::now() < until {
            if self.exited() {
                return;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Waits for a connection on a non-blocking listener while the peer lives.
fn accept<S>(peer: &mut Peer, mut f: impl FnMut() -> std::io::Result<S>) -> Result<S> {
    let until = Instant::now() + Duration::from_secs(10);
    loop {
        match f() {
            Ok(s) => return Ok(s),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
            Err(e) => return Err(e).context("accept"),
        }
        if peer.exited() || Instant::now() > until {
            bail!("the benchmark peer did not connect within 10 s");
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn sock_path(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("furrow-bench-{}-{tag}.sock", std::process::id()))
}

/// A session's resources that outlive the link: files to remove, the iceoryx2 prefix.
struct Session {
    link: Link,
    /// Dropped after the link: waits for the peer to see the end and exit.
    _peer: Peer,
    files: Vec<PathBuf>,
    prefix: Option<String>,
}

impl Drop for Session {
    fn drop(&mut self) {
        self.link.stop();
        // Close our side first (stream EOF), then wait for the peer (Peer's drop).
        self.link = Link::Stream(Box::new(std::io::Cursor::new(Vec::new())));
        for f in &self.files {
            let _ = std::fs::remove_file(f);
        }
    }
}

fn open(t: Transport, n: u64) -> Result<Session> {
    let tag = format!("{}-{n}", t.key());
    match t {
        Transport::Iox2Poll | Transport::Iox2Event => {
            let prefix = format!("furrow-bench-{}-{n}-", std::process::id());
            let link = if t == Transport::Iox2Poll {
                let (node, tx, rx) = raw_ports(&prefix, "ping", "pong")?;
                Link::Poll(tx, rx, node)
            } else {
                let bus = Bus::new("bench", "main", Some(&prefix))?;
                let tx = bus.sender::<PoseMsg>("ping")?;
                let rx = bus.receiver::<PoseMsg>("pong")?;
                Link::Event(Box::new((tx, rx, bus)))
            };
            let mut peer = Peer::spawn(t, &prefix, None)?;
            // Messages sent before the peer's ports exist are lost: ping until one comes back.
            let until = Instant::now() + Duration::from_secs(10);
            let mut link = link;
            for k in 0.. {
                if let Link::Poll(tx, _, _) = &link {
                    tx.update_connections()
                        .map_err(|e| crate::error::failed!("iceoryx2: {e:?}"))?;
                }
                if let Link::Event(e) = &link {
                    e.0.update_connections()?;
                }
                let hello = PoseMsg {
                    seq: STOP - 1 - k,
                    ..Default::default()
                };
                if link
                    .round_trip(&hello, Duration::from_millis(20))?
                    .is_some()
                {
                    break;
                }
                if peer.exited() || Instant::now() > until {
                    bail!("the {} peer did not answer within 10 s", t.label());
                }
            }
            Ok(Session {
                link,
                _peer: peer,
                files: vec![],
                prefix: Some(prefix),
            })
        }
        Transport::Tcp => {
            let l = TcpListener::bind("127.0.0.1:0").context("bind TCP on loopback")?;
            l.set_nonblocking(true)?;
            let addr = l.local_addr()?.to_string();
            let mut peer = Peer::spawn(t, &addr, None)?;
            let (s, _) = accept(&mut peer, || l.accept())?;
            s.set_nonblocking(false)?;
            s.set_nodelay(true)?;
            s.set_read_timeout(Some(REPLY_TIMEOUT))?;
            Ok(Session {
                link: Link::Stream(Box::new(s)),
                _peer: peer,
                files: vec![],
                prefix: None,
            })
        }
        Transport::UdsStream => {
            let path = sock_path(&tag);
            let _ = std::fs::remove_file(&path);
            let l =
                UnixListener::bind(&path).with_context(|| format!("bind {}", path.display()))?;
            l.set_nonblocking(true)?;
            let mut peer = Peer::spawn(t, &path.to_string_lossy(), None)?;
            let (s, _) = accept(&mut peer, || l.accept())?;
            s.set_nonblocking(false)?;
            s.set_read_timeout(Some(REPLY_TIMEOUT))?;
            Ok(Session {
                link: Link::Stream(Box::new(s)),
                _peer: peer,
                files: vec![path],
                prefix: None,
            })
        }
        Transport::UdsDgram => {
            let (mine, theirs) = (
                sock_path(&format!("{tag}-a")),
                sock_path(&format!("{tag}-b")),
            );
            let _ = std::fs::remove_file(&mine);
            let _ = std::fs::remove_file(&theirs);
            let s =
                UnixDatagram::bind(&mine).with_context(|| format!("bind {}", mine.display()))?;
            s.set_nonblocking(true)?;
            let mut peer =
                Peer::spawn(t, &mine.to_string_lossy(), Some(&theirs.to_string_lossy()))?;
            let mut b = [0u8; WIRE];
            accept(&mut peer, || s.recv(&mut b))?;
            s.set_nonblocking(false)?;
            s.connect(&theirs)
                .with_context(|| format!("connect to {}", theirs.display()))?;
            s.set_read_timeout(Some(REPLY_TIMEOUT))?;
            Ok(Session {
                link: Link::Dgram(Box::new(s)),
                _peer: peer,
                files: vec![mine, theirs],
                prefix: None,
            })
        }
        Transport::Udp => {
            let s = UdpSocket::bind("127.0.0.1:0").context("bind UDP on loopback")?;
            s.set_nonblocking(true)?;
            let addr = s.local_addr()?.to_string();
            let mut peer = Peer::spawn(t, &addr, None)?;
            let mut b = [0u8; WIRE];
            let (_, from) = accept(&mut peer, || s.recv_from(&mut b))?;
            s.set_nonblocking(false)?;
            s.connect(from)?;
            s.set_read_timeout(Some(REPLY_TIMEOUT))?;
            Ok(Session {
                link: Link::Dgram(Box::new(s)),
                _peer: peer,
                files: vec![],
                prefix: None,
            })
        }
    }
}

/// One round of one contender: a fresh peer, `warmup` unrecorded round trips, then `n`
/// recorded into `out` (ns).
fn session(c: Contender, id: u64, warmup: u64, n: u64, out: &mut Vec<u64>) -> Result<()> {
    let t = c.t;
    let prefix;
    {
        let _pin = Pin::new(c.pinned);
        let mut s = open(t, id).with_context(|| format!("{}: cannot connect", t.label()))?;
        prefix = s.prefix.clone();
        let mut ping = PoseMsg {
            x: 7.1,
            y: 0.25,
            theta: 1.62,
            v: 1.0,
            omega: 1.0 / 7.0,
            var_x: 1e-4,
            var_y: 1e-4,
            var_theta: 1e-3,
            source: 1,
            ..Default::default()
        };
        for i in 0..warmup + n {
            ping.seq = i;
            ping.valid_ns = i * 10_000_000;
            let t0 = Instant::now();
            let pong = s.link.round_trip(&ping, REPLY_TIMEOUT)?;
            let dt = t0.elapsed().as_nanos() as u64;
            match pong {
                Some(p) if p == ping => {}
                Some(_) => bail!("{}: the echo of round trip {i} differs", t.label()),
                None => bail!("{}: no echo within {REPLY_TIMEOUT:?}", t.label()),
            }
            if i >= warmup {
                out.push(dt);
            }
        }
        drop(s);
    }
    if let Some(p) = prefix {
        let _ = cleanup_dead_nodes(Some(&p));
        remove_prefix_files(&p);
    }
    Ok(())
}

/// `furrow bench ipc`.
pub fn run(samples: Option<u64>) -> Result<Report> {
    let total = samples.unwrap_or(DEFAULT_SAMPLES);
    let rounds = ROUNDS.min(total);
    let mut data: Vec<Vec<u64>> = ALL
        .iter()
        .map(|_| Vec::with_capacity(total as usize))
        .collect();
    // Median of each session (round) per contender: shows when rounds fall in two modes.
    let mut medians: Vec<Vec<f64>> = vec![Vec::new(); ALL.len()];
    let mut id = 0;
    for r in 0..rounds {
        // Round r's share; the remainder goes to the first rounds.
        let n = total / rounds + u64::from(r < total % rounds);
        let warmup = n.clamp(10, 1000);
        for j in 0..ALL.len() {
            let k = (r as usize + j) % ALL.len();
            let start = data[k].len();
            session(ALL[k], id, warmup, n, &mut data[k])?;
            let mut this = data[k][start..].to_vec();
            if let Some(st) = Stats::of_ns(&mut this) {
                medians[k].push(st.p50_us);
            }
            id += 1;
        }
        super::progress(&format!("ipc: round {}/{rounds}", r + 1));
    }
    super::progress_done();
    let stats: Vec<Stats> = data
        .iter_mut()
        .map(|d| Stats::of_ns(d).expect("every contender has samples"))
        .collect();
    Ok(summarize(&stats, &medians, total, rounds))
}

fn summarize(stats: &[Stats], medians: &[Vec<f64>], total: u64, rounds: u64) -> Report {
    let base = stats[0];
    let event = stats[1];
    let ratio = |s: &Stats, b: &Stats| -> Vec<f64> {
        s.row().iter().zip(b.row()).map(|(a, b)| a / b).collect()
    };
    let mut table = Table::new(&[
        "round trip (µs)",
        "p50",
        "p90",
        "p99",
        "p99.9",
        "max",
        "p50 ×",
        "p99.9 ×",
        "round p50s",
    ]);
    let mut contenders = Vec::new();
    for ((t, s), m) in ALL.iter().zip(stats).zip(medians) {
        let r = ratio(s, &base);
        let mut cells = vec![t.label()];
        cells.extend(s.row().iter().map(|&v| us(v)));
        cells.push(format!("{:.1}", r[0]));
        cells.push(format!("{:.1}", r[3]));
        let lo = m.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = m.iter().copied().fold(0.0, f64::max);
        cells.push(format!("{}–{}", us(lo), us(hi)));
        table.row(cells);
        contenders.push(json!({
            "key": t.key(),
            "label": t.label(),
            "pinned_to_one_cpu": t.pinned,
            "stats": s,
            "session_p50_us": m,
            "ratio_to_iox2_poll": {"p50": r[0], "p90": r[1], "p99": r[2], "p999": r[3], "max": r[4]},
            "ratio_to_iox2_event": {
                "p50": s.p50_us / event.p50_us, "p999": s.p999_us / event.p999_us
            },
        }));
    }
    let sockets: Vec<&Stats> = ALL
        .iter()
        .zip(stats)
        .filter(|(c, _)| c.t.is_socket())
        .map(|(_, s)| s)
        .collect();
    let uds_p50 = ALL
        .iter()
        .zip(stats)
        .filter(|(c, _)| matches!(c.t, Transport::UdsStream | Transport::UdsDgram))
        .map(|(_, s)| s.p50_us)
        .fold(f64::INFINITY, f64::min);
    let sock_p999 = sockets
        .iter()
        .map(|s| s.p999_us)
        .fold(f64::INFINITY, f64::min);
    let mut targets = Vec::new();
    for (name, s) in [("busy-poll", base), ("event wake-up", event)] {
        targets.push(Target::at_least(
            &format!("iceoryx2 {name} p50 vs the faster Unix socket's (× lower)"),
            3.0,
            uds_p50 / s.p50_us,
            "×",
        ));
        targets.push(Target::new(
            &format!("iceoryx2 {name} p99.9 below every socket's (µs)"),
            format!("< {}", us(sock_p999)),
            s.p999_us,
            s.p999_us < sock_p999,
            "µs",
        ));
    }
    let text = format!(
        "{total} round trips per contender in {rounds} alternating rounds, PoseMsg ({} bytes in \
         shared memory, {WIRE} on a socket); × = ratio to iceoryx2 busy-poll; round p50s = lowest \
         and highest median of one round (a fresh connection)\n{}",
        std::mem::size_of::<PoseMsg>(),
        table.render()
    );
    Report {
        name: "ipc",
        text,
        results: json!({
            "round_trips_per_contender": total,
            "rounds": rounds,
            "message": "PoseMsg",
            "contenders": contenders,
        }),
        targets,
    }
}

/// `furrow bench peer`: echoes every pose until the stop message, end of input or 10 s idle.
pub fn peer(a: PeerOptions) -> Result<()> {
    let idle = || crate::error::failed!("peer: nothing received for {PEER_IDLE:?}; giving up");
    match a.transport {
        Transport::Iox2Poll => {
            let (_node, tx, rx) = raw_ports(&a.endpoint, "pong", "ping")?;
            let mut last = Instant::now();
            let mut spins = 0u32;
            loop {
                let got = rx
                    .receive()
                    .map_err(|e| crate::error::failed!("iceoryx2 receive: {e:?}"))?;
                if let Some(s) = got {
                    if s.seq == STOP {
                        return Ok(());
                    }
                    let m = *s;
                    drop(s);
                    tx.send_copy(m)
                        .map_err(|e| crate::error::failed!("iceoryx2 send: {e:?}"))?;
                    last = Instant::now();
                    continue;
                }
                spins = spins.wrapping_add(1);
                if spins.is_multiple_of(4096) {
                    tx.update_connections()
                        .map_err(|e| crate::error::failed!("iceoryx2: {e:?}"))?;
                    if last.elapsed() > PEER_IDLE {
                        return Err(idle());
                    }
                }
            }
        }
        Transport::Iox2Event => {
            let bus = Bus::new("bench", "peer", Some(&a.endpoint))?;
            let tx = bus.sender::<PoseMsg>("pong")?;
            let rx = bus.receiver::<PoseMsg>("ping")?;
            let mut last = Instant::now();
            loop {
                match rx.wait(Duration::from_millis(100))? {
                    Some(m) if m.seq == STOP => return Ok(()),
                    Some(m) => {
                        tx.send(&m)?;
                        last = Instant::now();
                    }
                    None => {
                        tx.update_connections()?;
                        if bus.stop_requested() {
                            return Ok(());
                        }
                        if last.elapsed() > PEER_IDLE {
                            return Err(idle());
                        }
                    }
                }
            }
        }
        Transport::Tcp => {
            let s = TcpStream::connect(&a.endpoint)
                .with_context(|| format!("peer: connect to {}", a.endpoint))?;
            s.set_nodelay(true)?;
            s.set_read_timeout(Some(PEER_IDLE))?;
            echo_stream(s)
        }
        Transport::UdsStream => {
            let s = UnixStream::connect(&a.endpoint)
                .with_context(|| format!("peer: connect to {}", a.endpoint))?;
            s.set_read_timeout(Some(PEER_IDLE))?;
            echo_stream(s)
        }
        Transport::UdsDgram => {
            let local = a
                .local
                .as_deref()
                .context("peer: a Unix datagram peer needs --local PATH")?;
            let s = UnixDatagram::bind(local).with_context(|| format!("peer: bind {local}"))?;
            s.connect(&a.endpoint)
                .with_context(|| format!("peer: connect to {}", a.endpoint))?;
            s.set_read_timeout(Some(PEER_IDLE))?;
            echo_dgram(&s)
        }
        Transport::Udp => {
            let s = UdpSocket::bind("127.0.0.1:0").context("peer: bind UDP")?;
            s.connect(&a.endpoint)
                .with_context(|| format!("peer: connect to {}", a.endpoint))?;
            s.set_read_timeout(Some(PEER_IDLE))?;
            echo_dgram(&s)
        }
    }
}

fn echo_stream<S: Read + Write>(mut s: S) -> Result<()> {
    let mut b = [0u8; WIRE];
    loop {
        match s.read_exact(&mut b) {
            Ok(()) => s.write_all(&b).context("peer: write")?,
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(e).context("peer: read"),
        }
    }
}

fn echo_dgram(s: &dyn Datagram) -> Result<()> {
    let mut b = [0u8; WIRE];
    // The hello tells the parent where we are.
    s.send(&b).context("peer: send hello")?;
    loop {
        let n = s.recv(&mut b).context("peer: receive")?;
        if n == WIRE && decode(&b).seq == STOP {
            return Ok(());
        }
        s.send(&b[..n]).context("peer: send")?;
    }
}
