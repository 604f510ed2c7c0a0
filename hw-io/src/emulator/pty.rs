//! A pseudo-terminal that plays a device, with a stable symlink to its slave side.

use serialport::{SerialPort, TTYPort};

use crate::error::Error;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The emulator's end of a device: the pty master, the slave kept open (so that the line
/// settings stay raw and the master never sees a hang-up between clients), and a symlink
/// `link → /dev/pts/N` that clients open like `/dev/serial/by-id/…`.
pub struct PtyDevice {
    master: TTYPort,
    _slave: TTYPort,
    tty: PathBuf,
    link: PathBuf,
}

impl PtyDevice {
    /// Opens a pair and points `link` at its slave (replacing what was there, atomically).
    pub fn create(link: &Path) -> Result<PtyDevice, Error> {
        let (master, slave) = TTYPort::pair().map_err(|e| Error::Os {
            what: format!("cannot create a pseudo-terminal for {}", link.display()),
            detail: format!("{e} (is /dev/ptmx available?)"),
        })?;
        // The slave is kept without a lock (`pair` takes none), so a client can open it
        // exclusively (serialport's default: TIOCEXCL and an exclusive flock).
        let tty = PathBuf::from(slave.name().unwrap_or_default());
        if tty.as_os_str().is_empty() {
            return Err(Error::Os {
                what: "pseudo-terminal".into(),
                detail: "it has no slave name".into(),
            });
        }
        let tmp = link.with_extension("tmp-link");
        let _ = std::fs::remove_file(&tmp);
        std::os::unix::fs::symlink(&tty, &tmp)
            .and_then(|_| std::fs::rename(&tmp, link))
            .map_err(|e| Error::Os {
                what: format!(
                    "cannot create the symlink {} -> {}",
                    link.display(),
                    tty.display()
                ),
                detail: format!("{e} (is the directory writable?)"),
            })?;
        Ok(PtyDevice {
            master,
            _slave: slave,
            tty,
            link: link.to_path_buf(),
        })
    }

    /// The slave device (`/dev/pts/N`).
    pub fn tty(&self) -> &Path {
        &self.tty
    }

    /// The symlink clients open.
    pub fn link(&self) -> &Path {
        &self.link
    }

    /// Writes as much of `bytes` as the terminal takes without waiting; returns how much.
    /// A client that does not read lets the kernel buffer fill; the rest is dropped, as a
    /// UART drops what nobody reads.
    pub fn write_nonblocking(&mut self, bytes: &[u8]) -> usize {
        let _ = self.master.set_timeout(Duration::ZERO);
        let mut done = 0;
        while done < bytes.len() {
            match self.master.write(&bytes[done..]) {
                Ok(0) | Err(_) => break,
                Ok(n) => done += n,
            }
        }
        done
    }

    /// Reads what the client sent, waiting at most `timeout`; 0 on timeout.
    pub fn read(&mut self, buf: &mut [u8], timeout: Duration) -> usize {
        let _ = self.master.set_timeout(timeout);
        self.master.read(buf).unwrap_or(0)
    }
}

impl Drop for PtyDevice {
    fn drop(&mut self) {
        // Remove the link only if it still points at this terminal.
        if std::fs::read_link(&self.link).ok().as_deref() == Some(self.tty.as_path()) {
            let _ = std::fs::remove_file(&self.link);
        }
    }
}
