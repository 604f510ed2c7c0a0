//! The bus's channels over Unix domain sockets (sequenced packets), for
//! `[runtime] transport = "unix"`: the same stack, the same messages, with a socket hand-off where iceoryx2 shares memory, so
//! `furrow bench e2e` can measure what shared memory saves on the real pipeline.
//!
//! A channel is a directory, `/tmp/furrow-uds-<uid>/<prefix>/<service name>/`; each receiver
//! listens on a `SOCK_SEQPACKET` socket in it (`<pid>-<n>.sock`, made listening under another
//! name and then renamed, so a sender never finds a socket that does not listen yet), and each
//! sender connects to every socket there and sends each message, its `#[repr(C)]` bytes as they
//! are, on each connection without blocking. Sequenced packets keep a message whole, and
//! unlike unconnected datagrams they are not held to `net.unix.max_dgram_qlen` (10 on most
//! systems) queued messages: a connection's queue is its sender's socket buffer, sized for [`BUFFER`] messages where the
//! process may raise it (as root, or with `net.core.wmem_max` large enough; else as many as
//! `wmem_max` holds).
//! Semantics beside iceoryx2's:
//! - when a connection's queue is full the newest message is dropped for that receiver
//!   (iceoryx2 overwrites the oldest);
//! - there is no history: a receiver gets what is sent after the sender connected to it. A
//!   sender looks for receivers whenever the channel's directory changed (a `stat` per send),
//!   so a receiver that appears, or comes back after a restart, gets the very next message
//!   (where the file system's time stamps tell two changes apart: nanoseconds on tmpfs);
//! - what discovery costs is on the socket side of any comparison: the `stat` per send, and an
//!   `accept` when a receiver finds no message waiting;
//! - the socket is its own wake-up: a blocked receiver wakes when a message arrives.
//!
//! Only the user's own processes can reach the sockets (the root directory is the user's, mode
//! 0700, checked), and only Furrow's of one run use its directory, so a message of the right
//! size is a message of the channel's type.

use crate::error::Error;
use crate::ipc::BUFFER;
use std::cell::{Cell, RefCell};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// Root of this user's runs' channel directories.
pub fn root() -> PathBuf {
    // SAFETY: geteuid(2) cannot fail.
    PathBuf::from(format!("/tmp/furrow-uds-{}", unsafe { libc::geteuid() }))
}

fn os(what: String) -> impl FnOnce(std::io::Error) -> Error {
    move |e| Error::Ipc(format!("{what}: {e}"))
}

/// The directory of a run's (`prefix`) channel `service`.
pub fn channel_dir(prefix: &str, service: &str) -> PathBuf {
    root().join(prefix).join(service)
}

fn make_dir(dir: &Path) -> Result<(), Error> {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt};
    let root = root();
    std::fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(dir)
        .map_err(os(format!("cannot create {}", dir.display())))?;
    let m =
        std::fs::symlink_metadata(&root).map_err(os(format!("cannot read {}", root.display())))?;
    // SAFETY: geteuid(2) cannot fail.
    let me = unsafe { libc::geteuid() };
    if !m.is_dir() || m.uid() != me || m.mode() & 0o077 != 0 {
        return Err(Error::Ipc(format!(
            "{} is not a directory of this user's (uid {me}) that only it can open: another \
             user's messages could reach this run; remove it (it holds only sockets of ended \
             runs) and start again",
            root.display()
        )));
    }
    Ok(())
}

/// Whether the process that made socket `path` (`<pid>-<n>.sock`) is gone.
fn owner_gone(path: &Path) -> bool {
    let pid = path
        .file_stem()
        .and_then(|s| s.to_str())
        .and_then(|s| s.split('-').next())
        .and_then(|p| p.parse::<libc::pid_t>().ok());
    match pid {
        // SAFETY: kill(2) with signal 0 only checks that the process exists.
        Some(pid) if pid > 0 => {
            let alive = unsafe { libc::kill(pid, 0) } == 0;
            !alive && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH)
        }
        _ => false,
    }
}

/// The receivers' sockets in `dir`.
fn sockets(dir: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<PathBuf> = rd
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "sock"))
        .collect();
    out.sort();
    out
}

/// A socket address for `path`.
pub(crate) fn address(path: &Path) -> Result<(libc::sockaddr_un, libc::socklen_t), Error> {
    use std::os::unix::ffi::OsStrExt;
    // SAFETY: sockaddr_un is plain data; all zeroes is a valid (empty) address.
    let mut a: libc::sockaddr_un = unsafe { std::mem::zeroed() };
    a.sun_family = libc::AF_UNIX as libc::sa_family_t;
    let bytes = path.as_os_str().as_bytes();
    if bytes.len() >= a.sun_path.len() {
        return Err(Error::Ipc(format!(
            "socket path {} is longer than a Unix socket address allows ({} bytes): use a \
             shorter --prefix or robot name",
            path.display(),
            a.sun_path.len() - 1
        )));
    }
    for (d, &s) in a.sun_path.iter_mut().zip(bytes) {
        *d = s as libc::c_char;
    }
    let len = std::mem::size_of::<libc::sa_family_t>() + bytes.len() + 1;
    Ok((a, len as libc::socklen_t))
}

/// A new `SOCK_SEQPACKET` socket, non-blocking.
fn seqpacket() -> Result<OwnedFd, Error> {
    // SAFETY: plain socket(2); the descriptor is owned at once.
    let fd = unsafe {
        libc::socket(
            libc::AF_UNIX,
            libc::SOCK_SEQPACKET | libc::SOCK_NONBLOCK | libc::SOCK_CLOEXEC,
            0,
        )
    };
    if fd < 0 {
        return Err(Error::Ipc(format!(
            "cannot create a Unix socket: {}",
            std::io::Error::last_os_error()
        )));
    }
    // SAFETY: `fd` is a new descriptor nothing else owns.
    Ok(unsafe { OwnedFd::from_raw_fd(fd) })
}

/// Sets a connection's send buffer (its queue): past `net.core.wmem_max` where allowed (as
/// root), else up to it.
fn send_buffer(fd: &OwnedFd, bytes: usize) {
    let want = bytes.min(libc::c_int::MAX as usize) as libc::c_int;
    for opt in [libc::SO_SNDBUFFORCE, libc::SO_SNDBUF] {
        // SAFETY: a c_int option value of the right size on our own socket.
        let r = unsafe {
            libc::setsockopt(
                fd.as_raw_fd(),
                libc::SOL_SOCKET,
                opt,
                (&want as *const libc::c_int).cast(),
                std::mem::size_of::<libc::c_int>() as libc::socklen_t,
            )
        };
        if r == 0 {
            return;
        }
    }
}

fn last_error() -> std::io::Error {
    std::io::Error::last_os_error()
}

/// Bytes of socket buffer for [`BUFFER`] queued messages of `size` bytes, the kernel's
/// bookkeeping of each (about 1 KiB) included.
pub fn queued(size: usize) -> usize {
    BUFFER * (size + 1024)
}

struct Peer {
    path: PathBuf,
    fd: OwnedFd,
}

/// Sends one channel's messages to every receiver socket in its directory.
pub struct Sender {
    dir: PathBuf,
    size: usize,
    peers: RefCell<Vec<Peer>>,
    /// The directory's modification time at the last look for receivers.
    scanned: Cell<Option<SystemTime>>,
}

impl Sender {
    /// A sender of messages of `size` bytes on the channel in `dir`.
    pub fn new(dir: &Path, size: usize) -> Result<Sender, Error> {
        make_dir(dir)?;
        Ok(Sender {
            dir: dir.to_path_buf(),
            size,
            peers: RefCell::new(Vec::new()),
            scanned: Cell::new(None),
        })
    }

    /// Receivers registered in the channel's directory.
    pub fn receivers(&self) -> usize {
        sockets(&self.dir).len()
    }

    /// The directory's modification time: a receiver that binds or leaves changes it.
    fn changed(&self) -> Option<SystemTime> {
        std::fs::metadata(&self.dir).and_then(|m| m.modified()).ok()
    }

    /// Connects to the receivers not connected yet.
    pub fn rescan(&self) -> Result<(), Error> {
        self.scanned.set(self.changed());
        let mut peers = self.peers.borrow_mut();
        for path in sockets(&self.dir) {
            if peers.iter().any(|p| p.path == path) {
                continue;
            }
            let fd = seqpacket()?;
            let (addr, len) = address(&path)?;
            // SAFETY: a valid sockaddr_un of `len` bytes on our own socket.
            let r = unsafe {
                libc::connect(
                    fd.as_raw_fd(),
                    (&addr as *const libc::sockaddr_un).cast(),
                    len,
                )
            };
            if r != 0 {
                match last_error().raw_os_error() {
                    // A socket nobody listens on, of a process that is gone (killed, so it
                    // could not remove it): the file goes. One whose process lives is tried
                    // again at the next send.
                    Some(libc::ECONNREFUSED) => {
                        if owner_gone(&path) {
                            let _ = std::fs::remove_file(&path);
                        } else {
                            self.scanned.set(None);
                        }
                    }
                    // Gone meanwhile, or its backlog is full: the next send looks again.
                    Some(libc::ENOENT | libc::EAGAIN) => self.scanned.set(None),
                    _ => {
                        return Err(Error::Ipc(format!(
                            "cannot connect to {}: {}",
                            path.display(),
                            last_error()
                        )))
                    }
                }
                continue;
            }
            send_buffer(&fd, queued(self.size));
            peers.push(Peer { path, fd });
        }
        Ok(())
    }

    /// Sends the `size` bytes at `msg` to every receiver; returns how many took it.
    ///
    /// # Safety
    /// `msg` must point to the sender's `size` readable bytes (a message of the channel's
    /// type).
    pub unsafe fn send(&self, msg: *const u8) -> Result<usize, Error> {
        let now = self.changed();
        if now.is_none() || now != self.scanned.get() {
            self.rescan()?;
        }
        let mut reached = 0;
        let mut peers = self.peers.borrow_mut();
        let mut i = 0;
        while i < peers.len() {
            // SAFETY: `msg` is `size` readable bytes (the caller's contract). The kernel copies
            // them, padding and all, as iceoryx2 copies a message into shared memory.
            let n = unsafe {
                libc::send(
                    peers[i].fd.as_raw_fd(),
                    msg.cast(),
                    self.size,
                    libc::MSG_DONTWAIT | libc::MSG_NOSIGNAL,
                )
            };
            if n >= 0 {
                reached += 1;
                i += 1;
                continue;
            }
            match last_error().raw_os_error() {
                // A full queue: this receiver misses this message.
                Some(libc::EAGAIN) => i += 1,
                // The receiver ended: its connection goes.
                Some(libc::EPIPE | libc::ECONNRESET | libc::ECONNREFUSED | libc::ENOTCONN) => {
                    peers.remove(i);
                }
                _ => {
                    return Err(Error::Ipc(format!(
                        "cannot send to {}: {}",
                        peers[i].path.display(),
                        last_error()
                    )))
                }
            }
        }
        Ok(reached)
    }
}

/// Receives one channel's messages: a listening socket of its own in the channel's directory,
/// and a connection per sender.
pub struct Receiver {
    path: PathBuf,
    size: usize,
    listener: OwnedFd,
    conns: RefCell<Vec<OwnedFd>>,
    /// The connection read first next time, so no sender is starved.
    next: Cell<usize>,
    /// What a wait polls: the listener and the connections (kept, so a wait allocates nothing
    /// once the connections are made).
    polled: RefCell<Vec<libc::pollfd>>,
}

impl Receiver {
    /// A receiver of messages of `size` bytes on the channel in `dir`.
    pub fn new(dir: &Path, size: usize) -> Result<Receiver, Error> {
        static N: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        make_dir(dir)?;
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = dir.join(format!("{}-{n}.sock", std::process::id()));
        // Bound and listening under another name first: a sender that finds the `.sock` can
        // connect at once.
        let making = path.with_extension("making");
        for p in [&path, &making] {
            let _ = std::fs::remove_file(p);
        }
        let listener = seqpacket()?;
        let (addr, len) = address(&making)?;
        // SAFETY: a valid sockaddr_un of `len` bytes on our own socket; then listen(2).
        let r = unsafe {
            let r = libc::bind(
                listener.as_raw_fd(),
                (&addr as *const libc::sockaddr_un).cast(),
                len,
            );
            if r == 0 {
                libc::listen(listener.as_raw_fd(), 64)
            } else {
                r
            }
        };
        if r != 0 {
            let e = last_error();
            let _ = std::fs::remove_file(&making);
            return Err(Error::Ipc(format!(
                "cannot listen on {}: {e}",
                making.display()
            )));
        }
        std::fs::rename(&making, &path).map_err(|e| {
            let _ = std::fs::remove_file(&making);
            Error::Ipc(format!(
                "cannot name {} {}: {e}",
                making.display(),
                path.display()
            ))
        })?;
        Ok(Receiver {
            path,
            size,
            listener,
            conns: RefCell::new(Vec::new()),
            next: Cell::new(0),
            polled: RefCell::new(Vec::new()),
        })
    }

    /// Takes the connections of senders that arrived; returns how many.
    fn accept(&self) -> Result<usize, Error> {
        let mut n = 0;
        loop {
            // SAFETY: accept4(2) on our listening socket, no address asked for.
            let fd = unsafe {
                libc::accept4(
                    self.listener.as_raw_fd(),
                    std::ptr::null_mut(),
                    std::ptr::null_mut(),
                    libc::SOCK_NONBLOCK | libc::SOCK_CLOEXEC,
                )
            };
            if fd < 0 {
                return match last_error().raw_os_error() {
                    Some(libc::EAGAIN | libc::EINTR | libc::ECONNABORTED) => Ok(n),
                    _ => Err(Error::Ipc(format!(
                        "cannot accept on {}: {}",
                        self.path.display(),
                        last_error()
                    ))),
                };
            }
            // SAFETY: a new descriptor nothing else owns. (A Unix connection's queue is its
            // sender's buffer: nothing to size here.)
            let fd = unsafe { OwnedFd::from_raw_fd(fd) };
            self.conns.borrow_mut().push(fd);
            n += 1;
        }
    }

    /// The next message into `out`, if one is waiting: `Ok(true)` when one was taken.
    ///
    /// # Safety
    /// `out` must point to the receiver's `size` writable bytes.
    pub unsafe fn try_recv(&self, out: *mut u8) -> Result<bool, Error> {
        // The connections first: a message waiting costs one receive, not an accept as well.
        // SAFETY: the caller's contract, passed on.
        if unsafe { self.recv_any(out)? } {
            return Ok(true);
        }
        if self.accept()? == 0 {
            return Ok(false);
        }
        // SAFETY: as above.
        unsafe { self.recv_any(out) }
    }

    /// A message from any connection, starting after the last one served.
    ///
    /// # Safety
    /// As [`Receiver::try_recv`].
    unsafe fn recv_any(&self, out: *mut u8) -> Result<bool, Error> {
        let mut conns = self.conns.borrow_mut();
        let mut tried = 0;
        while tried < conns.len() {
            let i = (self.next.get() + tried) % conns.len();
            // SAFETY: `out` is `size` writable bytes (the caller's contract).
            let n = unsafe {
                libc::recv(
                    conns[i].as_raw_fd(),
                    out.cast(),
                    self.size,
                    libc::MSG_DONTWAIT | libc::MSG_TRUNC,
                )
            };
            if n < 0 {
                match last_error().raw_os_error() {
                    Some(libc::EAGAIN | libc::EINTR) => tried += 1,
                    // The sender is gone: its connection goes, the others are still tried.
                    Some(libc::ECONNRESET) => {
                        conns.remove(i);
                    }
                    _ => {
                        return Err(Error::Ipc(format!(
                            "cannot receive on {}: {}",
                            self.path.display(),
                            last_error()
                        )))
                    }
                }
                continue;
            }
            if n == 0 {
                // The sender closed its end (it ended or restarted).
                conns.remove(i);
                continue;
            }
            if n as usize != self.size {
                return Err(Error::Ipc(format!(
                    "{}: a message of {n} bytes where messages are {}: another program writes \
                     into this run's sockets",
                    self.path.display(),
                    self.size
                )));
            }
            self.next.set((i + 1) % conns.len());
            return Ok(true);
        }
        Ok(false)
    }

    /// Blocks until a message or a sender is waiting, or `timeout` passed; false on a
    /// timeout or a signal.
    pub fn wait_readable(&self, timeout: Duration) -> Result<bool, Error> {
        let mut fds = self.polled.borrow_mut();
        fds.clear();
        for fd in std::iter::once(&self.listener).chain(self.conns.borrow().iter()) {
            fds.push(libc::pollfd {
                fd: fd.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            });
        }
        let ts = libc::timespec {
            tv_sec: timeout.as_secs().min(i32::MAX as u64) as libc::time_t,
            tv_nsec: timeout.subsec_nanos() as libc::c_long,
        };
        // SAFETY: `fds` is a valid array of pollfd, a valid timespec, no signal mask change.
        let r = unsafe {
            libc::ppoll(
                fds.as_mut_ptr(),
                fds.len() as libc::nfds_t,
                &ts,
                std::ptr::null(),
            )
        };
        if r < 0 {
            return match last_error().raw_os_error() {
                Some(libc::EINTR) => Ok(false),
                _ => Err(Error::Ipc(format!(
                    "cannot wait on {}: {}",
                    self.path.display(),
                    last_error()
                ))),
            };
        }
        Ok(r > 0)
    }
}

impl Drop for Receiver {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Removes the channel directories of the run `prefix`; true when there were any.
pub fn remove_run(prefix: &str) -> bool {
    std::fs::remove_dir_all(root().join(prefix)).is_ok()
}
