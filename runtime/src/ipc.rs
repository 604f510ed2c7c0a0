//! Typed iceoryx2 channels for Furrow's messages.
//!
//! A [`Bus`] is one iceoryx2 node of one robot. Each channel is two iceoryx2 services with the
//! same name `<robot>/<topic>`: publish-subscribe carrying the `#[repr(C)]` message itself (no
//! serialisation), and an event service the publisher notifies after each send, so a receiver
//! blocks on [`Receiver::wait`] instead of sleep-polling. The robot's name in every service name
//! keeps two robots on one machine apart; the iceoryx2 `global.prefix` (from
//! [`Bus::new`]'s `prefix`) keeps tests apart.
//!
//! [`Bus::over`] `Transport::Unix` carries the same channels over Unix sockets
//! instead ([`crate::uds`]), to measure the stack with a socket hand-off; the node, its
//! signals and its liveness stay iceoryx2's.

use core::fmt::Debug;
use core::time::Duration;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
/// The bound of every message type sent through a [`Bus`].
pub use iceoryx2::prelude::ZeroCopySend;
use iceoryx2::prelude::*;

/// Messages a receiver can hold before the oldest is overwritten: 1024 periods, 1 s at 1 kHz,
/// covers a logger that stalls for a chunk compression or a page fault without loss.
pub const BUFFER: usize = 1024;

use crate::error::Error;
use crate::uds;
pub use furrow_control::config::Transport;

/// The publish-subscribe service of a channel.
type PubSub<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;
/// The event service of a channel.
type Events = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

fn ctx<E: Debug>(what: String) -> impl FnOnce(E) -> Error {
    move |e| Error::Ipc(format!("{what}: {e:?}"))
}

/// One iceoryx2 node of one robot.
pub struct Bus {
    node: Node<ipc::Service>,
    robot: String,
    config: Config,
    /// The run's prefix, naming its socket directories.
    prefix: String,
    transport: Transport,
}

impl Bus {
    /// A node named `<robot>-<role>`; `prefix` sets iceoryx2's `global.prefix` (tests give each
    /// run its own, so parallel runs never share services); `None` keeps the default.
    pub fn new(robot: &str, role: &str, prefix: Option<&str>) -> Result<Self, Error> {
        let config = prefixed(prefix)?;
        let name = format!("{robot}-{role}");
        let node_name = NodeName::new(&name)
            .map_err(ctx(format!("'{name}' is not a valid iceoryx2 node name")))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            // SIGINT/SIGTERM become a stop request the loops poll (`stop_requested`).
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(ctx(format!("cannot create iceoryx2 node {name}")))?;
        Ok(Bus {
            node,
            robot: robot.to_string(),
            config,
            prefix: prefix.unwrap_or("default").to_string(),
            transport: Transport::Iceoryx2,
        })
    }

    /// The bus with its channels over `transport`.
    pub fn over(mut self, transport: Transport) -> Self {
        self.transport = transport;
        self
    }

    /// The service name of `topic` for this robot.
    pub fn service_name(&self, topic: &str) -> String {
        format!("{}/{}", self.robot, topic.trim_start_matches('/'))
    }

    /// The iceoryx2 config in use (its prefix).
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// True once SIGINT or SIGTERM arrived (the node's handler records them). What
    /// `Node::wait(0)` checks, without its `nanosleep(0)`: a system call in every period of
    /// every control process.
    pub fn stop_requested(&self) -> bool {
        iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
    }

    fn services<T: ZeroCopySend + Debug + Copy + 'static>(
        &self,
        topic: &str,
    ) -> Result<(PubSub<T>, Events), Error> {
        let name = self.service_name(topic);
        let sname: ServiceName = name
            .as_str()
            .try_into()
            .map_err(ctx(format!("'{name}' is not a valid service name")))?;
        let ps = self
            .node
            .service_builder(&sname)
            .publish_subscribe::<T>()
            // A late or slow receiver gets the newest data, never stalls the sender.
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(BUFFER)
            // A receiver whose connection is established late still gets what it missed.
            .history_size(BUFFER / 2)
            .max_publishers(8)
            .max_subscribers(8)
            .open_or_create()
            .map_err(ctx(format!("cannot open publish-subscribe service {name}")))?;
        let ev = self
            .node
            .service_builder(&sname)
            .event()
            .max_notifiers(8)
            .max_listeners(8)
            .open_or_create()
            .map_err(ctx(format!("cannot open event service {name}")))?;
        Ok((ps, ev))
    }

    /// A sender on `topic`.
    pub fn sender<T: ZeroCopySend + Debug + Copy + 'static>(
        &self,
        topic: &str,
    ) -> Result<Sender<T>, Error> {
        let name = self.service_name(topic);
        if self.transport == Transport::Unix {
            return Ok(Sender {
                path: SendPath::Unix(uds::Sender::new(
                    &uds::channel_dir(&self.prefix, &name),
                    std::mem::size_of::<T>(),
                )?),
                name,
                expect: std::cell::Cell::new(None),
            });
        }
        let (ps, ev) = self.services::<T>(topic)?;
        let publisher = ps
            .publisher_builder()
            .create()
            .map_err(ctx(format!("cannot create publisher {name}")))?;
        let notifier = ev
            .notifier_builder()
            .create()
            .map_err(ctx(format!("cannot create notifier {name}")))?;
        Ok(Sender {
            path: SendPath::Shm {
                publisher,
                notifier,
                factory: ps,
            },
            name,
            expect: std::cell::Cell::new(None),
        })
    }

    /// A receiver on `topic`.
    pub fn receiver<T: ZeroCopySend + Debug + Copy + 'static>(
        &self,
        topic: &str,
    ) -> Result<Receiver<T>, Error> {
        let name = self.service_name(topic);
        let code = furrow_control::msg::topic::code(topic);
        if self.transport == Transport::Unix {
            let dir = uds::channel_dir(&self.prefix, &name);
            return Ok(Receiver {
                path: RecvPath::Unix(uds::Receiver::new(&dir, std::mem::size_of::<T>())?),
                name,
                code,
            });
        }
        let (ps, ev) = self.services::<T>(topic)?;
        let subscriber = ps
            .subscriber_builder()
            .buffer_size(BUFFER)
            .create()
            .map_err(ctx(format!("cannot create subscriber {name}")))?;
        let listener = ev
            .listener_builder()
            .create()
            .map_err(ctx(format!("cannot create listener {name}")))?;
        Ok(Receiver {
            path: RecvPath::Shm {
                subscriber,
                listener,
            },
            name,
            code,
        })
    }
}

/// Sends one message type on one channel.
pub struct Sender<T: ZeroCopySend + Debug + Copy + 'static> {
    path: SendPath<T>,
    name: String,
    /// Receivers the next send must reach ([`Sender::expect`]).
    expect: std::cell::Cell<Option<usize>>,
}

// The shared-memory ports are the stack's path: inline, not behind a box.
#[allow(clippy::large_enum_variant)]
enum SendPath<T: ZeroCopySend + Debug + Copy + 'static> {
    Shm {
        publisher: Publisher<ipc::Service, T, ()>,
        notifier: Notifier<ipc::Service>,
        factory: PubSub<T>,
    },
    Unix(uds::Sender),
}

impl<T: ZeroCopySend + Debug + Copy + 'static> Sender<T> {
    /// Copies `msg` into a loaned shared-memory sample, sends it and wakes the receivers.
    pub fn send(&self, msg: &T) -> Result<(), Error> {
        let (publisher, notifier) = match &self.path {
            SendPath::Shm {
                publisher,
                notifier,
                ..
            } => (publisher, notifier),
            SendPath::Unix(s) => {
                // SAFETY: `msg` is a whole `T`, `size_of::<T>()` readable bytes.
                let reached = unsafe { s.send((msg as *const T).cast())? };
                return self.reached(reached);
            }
        };
        let sample = publisher
            .loan_uninit()
            .map_err(|e| Error::Ipc(format!("cannot loan a sample on {}: {e:?}", self.name)))?;
        let reached = sample
            .write_payload(*msg)
            .send()
            .map_err(|e| Error::Ipc(format!("cannot send on {}: {e:?}", self.name)))?;
        self.reached(reached)?;
        notifier
            .notify()
            .map_err(|e| Error::Ipc(format!("cannot notify {}: {e:?}", self.name)))?;
        Ok(())
    }

    /// Checks the first send after [`Sender::expect`] against the receivers it reached.
    fn reached(&self, reached: usize) -> Result<(), Error> {
        if let Some(want) = self.expect.take() {
            if reached < want {
                return Err(Error::Ipc(format!(
                    "{}: the first message reached {reached} of the {want} receivers that had \
                     connected (iceoryx2 failed to connect to a receiver and does not retry); \
                     start the run again",
                    self.name
                )));
            }
        }
        Ok(())
    }

    /// The next send must reach at least `receivers` receivers, else it fails naming the
    /// channel. Set once every expected receiver has registered: iceoryx2 0.10 only warns (in
    /// a log we do not show) when it cannot connect to a registered receiver, and never
    /// retries, so the receiver would get nothing, silently.
    pub fn expect(&self, receivers: usize) {
        self.expect.set(Some(receivers));
    }

    /// Number of receivers connected to the channel (all processes).
    pub fn receivers(&self) -> usize {
        use iceoryx2::service::port_factory::PortFactory as _;
        match &self.path {
            SendPath::Shm { factory, .. } => factory.dynamic_config().number_of_subscribers(),
            SendPath::Unix(s) => s.receivers(),
        }
    }

    /// Connects to receivers that appeared since the last call.
    pub fn update_connections(&self) -> Result<(), Error> {
        match &self.path {
            SendPath::Shm { publisher, .. } => publisher.update_connections().map_err(|e| {
                Error::Ipc(format!("cannot update connections of {}: {e:?}", self.name))
            }),
            SendPath::Unix(s) => s.rescan(),
        }
    }
}

/// A sender as the start-up sees it, whatever its message type.
pub trait Port {
    /// The channel's service name.
    fn name(&self) -> &str;
    /// Receivers registered on the channel.
    fn receivers(&self) -> usize;
    /// Connects to the registered receivers; the first send must then reach `expected`.
    fn connect(&self, expected: usize) -> Result<(), Error>;
}

impl<T: ZeroCopySend + Debug + Copy + 'static> Port for Sender<T> {
    fn name(&self) -> &str {
        &self.name
    }
    fn receivers(&self) -> usize {
        Sender::receivers(self)
    }
    fn connect(&self, expected: usize) -> Result<(), Error> {
        self.update_connections()?;
        self.expect(expected);
        Ok(())
    }
}

/// Receives one message type on one channel.
pub struct Receiver<T: ZeroCopySend + Debug + Copy + 'static> {
    path: RecvPath<T>,
    name: String,
    code: u32,
}

// The shared-memory ports are the stack's path: inline, not behind a box.
#[allow(clippy::large_enum_variant)]
enum RecvPath<T: ZeroCopySend + Debug + Copy + 'static> {
    Shm {
        subscriber: Subscriber<ipc::Service, T, ()>,
        listener: Listener<ipc::Service>,
    },
    Unix(uds::Receiver),
}

impl<T: ZeroCopySend + Debug + Copy + 'static> Receiver<T> {
    /// The channel's [`topic::code`](furrow_control::msg::topic::code), for a status that says
    /// what a process waits on.
    pub fn code(&self) -> u32 {
        self.code
    }

    /// The next message if one is waiting.
    pub fn try_recv(&self) -> Result<Option<T>, Error> {
        match &self.path {
            RecvPath::Shm { subscriber, .. } => {
                let s = subscriber
                    .receive()
                    .map_err(|e| Error::Ipc(format!("cannot receive on {}: {e:?}", self.name)))?;
                Ok(s.map(|s| *s))
            }
            RecvPath::Unix(r) => {
                let mut m = std::mem::MaybeUninit::<T>::uninit();
                // SAFETY: `m` is `size_of::<T>()` writable bytes; when a whole message of
                // that size was taken, it is a `T` a sender of this channel sent (the run's
                // sockets are its own), so it is initialised.
                unsafe { Ok(r.try_recv(m.as_mut_ptr().cast())?.then(|| m.assume_init())) }
            }
        }
    }

    /// Takes the wake-ups pending on the event service without waiting. A receiver that only
    /// polls calls it now and then: the notifications of its messages would otherwise fill the
    /// event's queue (iceoryx2 0.10 drops a notification to a full queue, with a warning).
    pub fn drain_wake_ups(&self) -> Result<u64, Error> {
        match &self.path {
            RecvPath::Shm { listener, .. } => listener.try_wait(|_| {}).map_err(|e| {
                Error::Ipc(format!("cannot take the wake-ups of {}: {e:?}", self.name))
            }),
            // A socket has no wake-ups apart from its messages.
            RecvPath::Unix(_) => Ok(0),
        }
    }

    /// The next message, blocking on the event service up to `timeout`. `None` only when the
    /// timeout passed (or a signal arrived: the caller checks for a stop).
    pub fn wait(&self, timeout: Duration) -> Result<Option<T>, Error> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            if let Some(m) = self.try_recv()? {
                return Ok(Some(m));
            }
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            // iceoryx2 0.10 turns a timeout below 1 µs into a socket timeout of {0, 0}, which
            // means "block forever": below 1 µs the wait is over.
            if left < Duration::from_micros(1) {
                return Ok(None);
            }
            let listener = match &self.path {
                RecvPath::Shm { listener, .. } => listener,
                RecvPath::Unix(r) => {
                    if !r.wait_readable(left)? {
                        // The timeout passed, or a signal came: the caller checks for a stop.
                        return Ok(None);
                    }
                    continue;
                }
            };
            // Drains every pending notification: one wake-up may stand for several sends, and
            // a message taken by `try_recv` leaves its notification behind, which wakes this
            // wait at once with nothing new — then it waits again for what is left.
            match listener.timed_wait(|_| {}, left) {
                Ok(_) => {}
                Err(iceoryx2::port::listener::ListenerWaitError::InterruptSignal) => {
                    return Ok(None)
                }
                Err(e) => return Err(Error::Ipc(format!("cannot wait on {}: {e:?}", self.name))),
            }
        }
    }
}

/// Removes every file iceoryx2 created under a run's unique `prefix` in /dev/shm and
/// /tmp/iceoryx2, and the run's socket directories ([`uds::root`]), once all of the run's
/// processes have ended; returns how many.
pub fn remove_prefix_files(prefix: &str) -> usize {
    let mut n = usize::from(uds::remove_run(prefix));
    for dir in [
        "/dev/shm",
        "/tmp/iceoryx2",
        "/tmp/iceoryx2/nodes",
        "/tmp/iceoryx2/services",
    ] {
        let Ok(rd) = std::fs::read_dir(dir) else {
            continue;
        };
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                let p = e.path();
                if std::fs::remove_file(&p)
                    .or_else(|_| std::fs::remove_dir_all(&p))
                    .is_ok()
                {
                    n += 1;
                }
            }
        }
    }
    n
}

/// The iceoryx2 config with `prefix` as its `global.prefix` (`None`: the default).
fn prefixed(prefix: Option<&str>) -> Result<Config, Error> {
    let mut config = Config::default();
    if let Some(p) = prefix {
        config.global.prefix = FileName::new(p.as_bytes()).map_err(ctx(format!(
            "'{p}' is not a valid iceoryx2 prefix (letters, digits, _ or -)"
        )))?;
    }
    Ok(config)
}

/// The iceoryx2 nodes of `config` whose process is alive: (node name, process id).
fn alive(config: &Config) -> Result<Vec<(String, u32)>, Error> {
    let mut alive = Vec::new();
    Node::<ipc::Service>::list(config, |state| {
        if let NodeState::<ipc::Service>::Alive(view) = state {
            if let Some(d) = view.details() {
                alive.push((d.name().as_str().to_string(), d.process_id().value() as u32));
            }
        }
        CallbackProgression::Continue
    })
    .map_err(ctx("cannot list iceoryx2 nodes".to_string()))?;
    Ok(alive)
}

/// The iceoryx2 nodes under `prefix` whose process is alive: (node name, process id).
pub fn live_nodes(prefix: Option<&str>) -> Result<Vec<(String, u32)>, Error> {
    alive(&prefixed(prefix)?)
}

impl Bus {
    /// True while the node `<robot>-<role>` of this bus's prefix is alive (its process runs,
    /// even if stopped); false once it died or its resources were removed.
    pub fn peer_alive(&self, role: &str) -> Result<bool, Error> {
        let name = format!("{}-{role}", self.robot);
        Ok(alive(&self.config)?.iter().any(|(n, _)| *n == name))
    }
}

/// Removes what dead nodes (crashed processes) left under `prefix`; returns how many.
pub fn cleanup_dead_nodes(prefix: Option<&str>) -> Result<usize, Error> {
    let config = prefixed(prefix)?;
    let mut n = 0;
    Node::<ipc::Service>::list(&config, |state| {
        if let NodeState::<ipc::Service>::Dead(view) = state {
            if view.try_remove_stale_resources().is_ok() {
                n += 1;
            }
        }
        CallbackProgression::Continue
    })
    .map_err(ctx("cannot list iceoryx2 nodes".to_string()))?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use furrow_control::msg::{PoseMsg, Stamped};
    use std::process::Command;

    const CHILD_ENV: &str = "FURROW_IPC_TEST_PREFIX";

    /// This test binary running only its ignored test `ipc::tests::<name>`, with `prefix` in
    /// `env`: the far end of a cross-process test.
    fn child_test(name: &str, env: &str, prefix: &str) -> Command {
        let mut c = Command::new(std::env::current_exe().unwrap());
        c.args([
            "--ignored",
            "--exact",
            &format!("ipc::tests::{name}"),
            "--nocapture",
        ])
        .env(env, prefix);
        c
    }

    fn cleanup(prefix: &str) {
        for dir in ["/dev/shm", "/tmp/iceoryx2"] {
            if let Ok(rd) = std::fs::read_dir(dir) {
                for e in rd.flatten() {
                    if e.file_name().to_string_lossy().contains(prefix) {
                        let _ = std::fs::remove_file(e.path())
                            .or_else(|_| std::fs::remove_dir_all(e.path()));
                    }
                }
            }
        }
    }

    /// A bus over Unix sockets under a prefix of this test's own.
    fn unix_bus(name: &str) -> (String, Bus) {
        let prefix = format!("{name}_{}_", std::process::id());
        let bus = Bus::new("r1", "t", Some(&prefix))
            .unwrap()
            .over(Transport::Unix);
        (prefix, bus)
    }

    /// Pose `k`, stamped `k` throughout.
    fn pose(k: u64) -> PoseMsg {
        let mut p = PoseMsg::default();
        p.stamp(k, k, k);
        p
    }

    #[test]
    fn unix_channels_queue_a_buffer_of_messages_per_receiver() {
        // A receiver that reads nothing while 4·BUFFER messages are sent gets the first ones,
        // in order, afterwards: at least BUFFER when the sender could size its buffer for them
        // (as root, or with net.core.wmem_max large enough), and never all (the newest are
        // dropped for it when its queue is full). A second receiver of the same channel that
        // reads as they come gets every one.
        let (prefix, bus) = unix_bus("furrow_ipc_unix");
        let (slow, fast) = (
            bus.receiver::<PoseMsg>("pose").unwrap(),
            bus.receiver::<PoseMsg>("pose").unwrap(),
        );
        let tx = bus.sender::<PoseMsg>("pose").unwrap();
        assert_eq!(tx.receivers(), 2);
        tx.connect(2).unwrap();
        let sent = 4 * BUFFER as u64;
        let mut fast_got = 0;
        for k in 0..sent {
            tx.send(&pose(k)).unwrap();
            let m = fast
                .wait(Duration::from_secs(1))
                .unwrap()
                .expect("the fast receiver's");
            assert_eq!(m.seq(), k);
            fast_got += 1;
        }
        let mut slow_got = Vec::new();
        while let Some(m) = slow.try_recv().unwrap() {
            slow_got.push(m.seq());
        }
        drop((slow, fast, tx));
        assert!(
            crate::uds::remove_run(&prefix),
            "the run's sockets are in their directory"
        );
        cleanup(&prefix);
        assert_eq!(fast_got, sent);
        let wmem_max: usize = std::fs::read_to_string("/proc/sys/net/core/wmem_max")
            .ok()
            .and_then(|s| s.trim().parse().ok())
            .unwrap_or(0);
        // SAFETY: geteuid(2) cannot fail.
        let sized = unsafe { libc::geteuid() } == 0
            || wmem_max >= crate::uds::queued(std::mem::size_of::<PoseMsg>());
        let least = if sized { BUFFER } else { 1 };
        assert!(
            (least..sent as usize).contains(&slow_got.len()),
            "{} of {sent} (sized for {BUFFER}: {sized})",
            slow_got.len()
        );
        assert!(slow_got.iter().enumerate().all(|(i, &s)| s == i as u64));
    }

    #[test]
    fn a_unix_receiver_that_comes_back_gets_the_next_message() {
        // A receiver that goes (a process that died) and one that comes (its restart): the
        // sender drops the first and serves the second from the next message on, which the
        // first send after `expect(1)` proves by reaching it.
        let (prefix, bus) = unix_bus("furrow_ipc_unix_back");
        let first = bus.receiver::<PoseMsg>("pose").unwrap();
        let tx = bus.sender::<PoseMsg>("pose").unwrap();
        tx.connect(1).unwrap();
        tx.send(&pose(0)).unwrap();
        assert_eq!(first.try_recv().unwrap().map(|m| m.seq()), Some(0));
        drop(first);
        // A receiver killed with -9 leaves its socket file behind, nobody listening on it.
        let dir = crate::uds::channel_dir(&prefix, &bus.service_name("pose"));
        let stale = dir.join("999999-0.sock");
        {
            let (addr, len) = crate::uds::address(&stale).unwrap();
            // SAFETY: a new socket bound to a valid address, then closed.
            unsafe {
                let fd = libc::socket(libc::AF_UNIX, libc::SOCK_SEQPACKET, 0);
                assert_eq!(
                    libc::bind(fd, (&addr as *const libc::sockaddr_un).cast(), len),
                    0
                );
                libc::close(fd);
            }
        }
        assert_eq!(tx.receivers(), 1, "the stale socket is still there");
        tx.send(&pose(1)).unwrap();
        assert!(
            !stale.exists(),
            "the sender removed the stale socket it could not reach"
        );
        let second = bus.receiver::<PoseMsg>("pose").unwrap();
        tx.expect(1);
        tx.send(&pose(2)).unwrap();
        let got = second
            .wait(Duration::from_secs(1))
            .unwrap()
            .map(|m| m.seq());
        drop((second, tx));
        assert!(crate::uds::remove_run(&prefix));
        cleanup(&prefix);
        assert_eq!(got, Some(2));
    }

    /// The far end of `pose_messages_cross_a_process_boundary`: echoes each pose back with x
    /// doubled. Ignored in normal runs; the parent test runs it in a child process.
    #[test]
    #[ignore]
    fn echo_child() {
        let Ok(prefix) = std::env::var(CHILD_ENV) else {
            return;
        };
        let bus = Bus::new("r1", "echo", Some(&prefix)).unwrap();
        let rx = bus.receiver::<PoseMsg>("pose").unwrap();
        let tx = bus.sender::<PoseMsg>("pose_echo").unwrap();
        for _ in 0..2000 {
            tx.update_connections().unwrap();
            if let Some(mut p) = rx.wait(Duration::from_millis(10)).unwrap() {
                p.x *= 2.0;
                tx.send(&p).unwrap();
                if p.seq == 99 {
                    return;
                }
            }
        }
        panic!("echo child timed out");
    }

    #[test]
    fn pose_messages_cross_a_process_boundary() {
        let prefix = format!("furrow_ipc_test_{}_", std::process::id());
        let bus = Bus::new("r1", "parent", Some(&prefix)).unwrap();
        let tx = bus.sender::<PoseMsg>("pose").unwrap();
        let rx = bus.receiver::<PoseMsg>("pose_echo").unwrap();
        let mut child = child_test("echo_child", CHILD_ENV, &prefix)
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let mut got = Vec::new();
        let mut seq = 0u64;
        for _ in 0..4000 {
            tx.update_connections().unwrap();
            if seq < 100 && got.len() as u64 == seq {
                let mut p = PoseMsg {
                    x: seq as f64 + 0.5,
                    theta: 1.0,
                    ..Default::default()
                };
                p.stamp(seq, 1000 + seq, 2000 + seq);
                tx.send(&p).unwrap();
                seq += 1;
            }
            if let Some(p) = rx.wait(Duration::from_millis(5)).unwrap() {
                got.push(p);
            }
            if got.len() == 100 {
                break;
            }
        }
        let status = child.wait().unwrap();
        cleanup(&prefix);
        assert!(status.success(), "echo child failed");
        // The child may have missed messages sent before it subscribed; those it got come back
        // intact, in order, with x doubled: fixed-size payloads cross the boundary bit-exact.
        assert_eq!(got.len(), 100, "all 100 poses echoed");
        for (i, p) in got.iter().enumerate() {
            assert_eq!(p.seq(), i as u64);
            assert_eq!(p.x, 2.0 * (i as f64 + 0.5));
            assert_eq!(
                (p.valid_ns, p.publish_ns, p.theta),
                (1000 + i as u64, 2000 + i as u64, 1.0)
            );
        }
    }

    const NOCONNECT_ENV: &str = "FURROW_IPC_NOCONNECT_PREFIX";

    fn set_open_files_limit(n: libc::rlim_t) -> libc::rlim_t {
        // SAFETY: getrlimit/setrlimit on a struct we own.
        unsafe {
            let mut r: libc::rlimit = std::mem::zeroed();
            libc::getrlimit(libc::RLIMIT_NOFILE, &mut r);
            let old = r.rlim_cur;
            r.rlim_cur = n;
            assert_eq!(libc::setrlimit(libc::RLIMIT_NOFILE, &r), 0);
            old
        }
    }

    /// The far end of `a_receiver_the_sender_could_not_connect_to_is_an_error`: a publisher
    /// created with no file descriptor left fails to connect to the registered receiver;
    /// iceoryx2 only warns and never retries. Ignored in normal runs (it lowers the process's
    /// open-file limit); the parent test runs it in a child process.
    #[test]
    #[ignore]
    fn unconnected_child() {
        let Ok(prefix) = std::env::var(NOCONNECT_ENV) else {
            return;
        };
        let bus = Bus::new("r1", "t", Some(&prefix)).unwrap();
        let rx = bus.receiver::<PoseMsg>("pose").unwrap();
        let (ps, ev) = bus.services::<PoseMsg>("pose").unwrap();
        // The lowest open-file limit with which the publisher can be made at all leaves no
        // descriptor for its connection. Searched, not computed: which descriptors the
        // harness and iceoryx2 hold differs from machine to machine (the limit caps the
        // descriptor's number, not the count).
        let open = std::fs::read_dir("/proc/self/fd").unwrap().count() as libc::rlim_t;
        let old = set_open_files_limit(open);
        let mut publisher = None;
        for limit in 3..open + 32 {
            set_open_files_limit(limit);
            if let Ok(p) = ps.publisher_builder().create() {
                publisher = Some(p);
                break;
            }
        }
        set_open_files_limit(old);
        let tx = Sender {
            path: SendPath::Shm {
                publisher: publisher.expect("a publisher with up to 32 more open files"),
                notifier: ev.notifier_builder().create().unwrap(),
                factory: ps,
            },
            name: "r1/pose".into(),
            expect: std::cell::Cell::new(None),
        };
        assert_eq!(tx.receivers(), 1, "the receiver is registered");
        tx.connect(1).unwrap();
        let e = tx.send(&PoseMsg::default()).unwrap_err().to_string();
        assert!(e.contains("reached 0 of the 1 receivers"), "{e}");
        assert!(
            rx.try_recv().unwrap().is_none(),
            "and it really got nothing"
        );
        println!("unconnected-child: detected");
    }

    #[test]
    fn a_receiver_the_sender_could_not_connect_to_is_an_error() {
        let prefix = format!("furrow_ipc_noconnect_{}_", std::process::id());
        let o = child_test("unconnected_child", NOCONNECT_ENV, &prefix)
            .output()
            .unwrap();
        cleanup(&prefix);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success() && out.contains("unconnected-child: detected"),
            "{out}{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }

    #[test]
    fn wait_returns_nothing_only_after_its_timeout() {
        // A message taken at once leaves its notification pending; the next wait must not
        // take that stale wake-up for a timeout (it did: back after 2 µs instead of 30 ms,
        // and the controller took it for a lost pose).
        let prefix = format!("furrow_ipcwait_{}_", std::process::id());
        let bus = Bus::new("wait", "t", Some(&prefix)).unwrap();
        let tx = bus.sender::<PoseMsg>("/pose").unwrap();
        let rx = bus.receiver::<PoseMsg>("/pose").unwrap();
        tx.update_connections().unwrap();
        for _ in 0..3 {
            tx.send(&PoseMsg::default()).unwrap();
            assert!(rx.wait(Duration::from_millis(30)).unwrap().is_some());
            let t = std::time::Instant::now();
            assert!(rx.wait(Duration::from_millis(30)).unwrap().is_none());
            assert!(
                t.elapsed() >= Duration::from_millis(30),
                "{:?}",
                t.elapsed()
            );
        }
        drop((rx, tx, bus));
        cleanup(&prefix);
    }
}
