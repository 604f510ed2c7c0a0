//! The three ways a device is reached: serial port, TCP stream, UDP datagrams.

use super::link::Connector;
use std::io::{self, Read, Write};
use std::net::{TcpStream, ToSocketAddrs, UdpSocket};
use std::path::PathBuf;
use std::time::Duration;

/// A serial port (USB CDC-ACM, FTDI, a UART, a pseudo-terminal) at a baud rate, 8N1, no flow
/// control. Opening flushes what the kernel buffered while nobody was reading.
///
/// `path` may be a stable symlink (`/dev/serial/by-id/usb-u-blox…`, or the emulator's
/// `DIR/gps`): it is resolved at every open, so a device that comes back under another
/// `/dev/ttyACMn` is found again.
#[derive(Debug, Clone)]
pub struct SerialConnector {
    /// Device path.
    pub path: PathBuf,
    /// Baud rate (ignored by pseudo-terminals and USB CDC devices, but set).
    pub baud: u32,
}

impl Connector for SerialConnector {
    type Conn = Box<dyn serialport::SerialPort>;

    fn connect(&mut self) -> io::Result<Self::Conn> {
        let path = self.path.to_string_lossy();
        let port = serialport::new(path.as_ref(), self.baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(Duration::from_millis(100))
            .open()
            .map_err(io::Error::from)?;
        Ok(port)
    }

    fn read(
        &mut self,
        conn: &mut Self::Conn,
        buf: &mut [u8],
        timeout: Duration,
    ) -> io::Result<usize> {
        conn.set_timeout(timeout).map_err(io::Error::from)?;
        match conn.read(buf) {
            // poll said readable and read gave nothing: the other end hung up.
            Ok(0) => Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "end of file (device hung up)",
            )),
            r => r,
        }
    }

    fn write(&mut self, conn: &mut Self::Conn, bytes: &[u8]) -> io::Result<()> {
        conn.set_timeout(Duration::from_millis(200))
            .map_err(io::Error::from)?;
        conn.write_all(bytes)
    }

    fn describe(&self) -> String {
        format!("serial port {} ({} baud)", self.path.display(), self.baud)
    }

    fn hint(&self) -> &'static str {
        "check that the device is plugged in and the path exists (ls -l /dev/serial/by-id/), \
         that this user may open it (group dialout), and that no other program holds it"
    }
}

/// A TCP server that streams bytes (a receiver's NMEA port, an NTRIP caster relay, `gpsd -N`
/// raw mode, `socat`), reconnected when the connection drops.
#[derive(Debug, Clone)]
pub struct TcpConnector {
    /// `host:port`.
    pub address: String,
    /// How long one connection attempt may take.
    pub connect_timeout: Duration,
}

impl Connector for TcpConnector {
    type Conn = TcpStream;

    fn connect(&mut self) -> io::Result<TcpStream> {
        let mut last = io::Error::new(io::ErrorKind::NotFound, "address resolved to nothing");
        for addr in self.address.to_socket_addrs()? {
            match TcpStream::connect_timeout(&addr, self.connect_timeout) {
                Ok(s) => {
                    let _ = s.set_nodelay(true);
                    return Ok(s);
                }
                Err(e) => last = e,
            }
        }
        Err(last)
    }

    fn read(
        &mut self,
        conn: &mut TcpStream,
        buf: &mut [u8],
        timeout: Duration,
    ) -> io::Result<usize> {
        conn.set_read_timeout(Some(timeout.max(Duration::from_millis(1))))?;
        match conn.read(buf) {
            Ok(0) => Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "connection closed by the server",
            )),
            r => r,
        }
    }

    fn write(&mut self, conn: &mut TcpStream, bytes: &[u8]) -> io::Result<()> {
        conn.set_write_timeout(Some(Duration::from_millis(500)))?;
        conn.write_all(bytes)
    }

    fn describe(&self) -> String {
        format!("TCP stream {}", self.address)
    }

    fn hint(&self) -> &'static str {
        "check the receiver's IP address and port, that its TCP NMEA output is enabled, \
         and the network between"
    }
}

/// NMEA sent as UDP datagrams to a local port (receivers' "UDP output" to a host).
#[derive(Debug, Clone)]
pub struct UdpConnector {
    /// Local `address:port` to bind, e.g. `0.0.0.0:10110` (the NMEA-over-IP port).
    pub bind: String,
}

impl Connector for UdpConnector {
    type Conn = UdpSocket;

    fn connect(&mut self) -> io::Result<UdpSocket> {
        UdpSocket::bind(&self.bind)
    }

    fn read(
        &mut self,
        conn: &mut UdpSocket,
        buf: &mut [u8],
        timeout: Duration,
    ) -> io::Result<usize> {
        conn.set_read_timeout(Some(timeout.max(Duration::from_millis(1))))?;
        // An empty datagram is "nothing", not an end of stream: UDP has none.
        conn.recv(buf)
    }

    fn write(&mut self, _conn: &mut UdpSocket, _bytes: &[u8]) -> io::Result<()> {
        Err(io::Error::new(
            io::ErrorKind::Unsupported,
            "a UDP NMEA input does not send",
        ))
    }

    fn describe(&self) -> String {
        format!("UDP socket {}", self.bind)
    }

    fn hint(&self) -> &'static str {
        "check that the port is free and that the receiver sends its UDP output to this host"
    }
}
