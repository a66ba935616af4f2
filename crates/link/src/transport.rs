//! Transports behind one type, chosen by an address string:
//!
//! | address | meaning |
//! |---|---|
//! | `udpin:HOST:PORT` | bind and listen; sends go to every peer heard from (at most 16) |
//! | `udpout:HOST:PORT` | send to HOST:PORT from an ephemeral port; receive its replies |
//! | `tcpin:HOST:PORT` | listen and serve one client at a time (a new client replaces it) |
//! | `tcpout:HOST:PORT` | connect to a TCP server |
//! | `serial:PATH:BAUD` | serial port (tokio-serial), e.g. `serial:/dev/ttyACM0:921600` |
//!
//! Bytes in, bytes out; framing is [`super::frame`]'s job.

use std::io;
use std::net::SocketAddr;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream, UdpSocket};

/// A parsed address.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Address {
    UdpIn(String),
    UdpOut(String),
    TcpIn(String),
    TcpOut(String),
    Serial { path: String, baud: u32 },
}

/// Why an address was refused.
#[derive(Debug, thiserror::Error)]
pub enum AddressError {
    #[error("address `{0}`: expected udpin:HOST:PORT, udpout:HOST:PORT, tcpin:HOST:PORT, tcpout:HOST:PORT or serial:PATH:BAUD")]
    Syntax(String),
    #[error("address `{0}`: bad port or baud rate")]
    Number(String),
}

impl std::str::FromStr for Address {
    type Err = AddressError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (scheme, rest) = s
            .split_once(':')
            .ok_or_else(|| AddressError::Syntax(s.into()))?;
        let host_port = |rest: &str| -> Result<String, AddressError> {
            let (h, p) = rest
                .rsplit_once(':')
                .ok_or_else(|| AddressError::Syntax(s.into()))?;
            if h.is_empty() {
                return Err(AddressError::Syntax(s.into()));
            }
            p.parse::<u16>()
                .map_err(|_| AddressError::Number(s.into()))?;
            Ok(rest.to_string())
        };
        Ok(match scheme {
            "udpin" => Address::UdpIn(host_port(rest)?),
            "udpout" => Address::UdpOut(host_port(rest)?),
            "tcpin" => Address::TcpIn(host_port(rest)?),
            "tcpout" => Address::TcpOut(host_port(rest)?),
            "serial" => {
                let (path, baud) = rest
                    .rsplit_once(':')
                    .ok_or_else(|| AddressError::Syntax(s.into()))?;
                let baud = baud
                    .parse::<u32>()
                    .map_err(|_| AddressError::Number(s.into()))?;
                if path.is_empty() || baud == 0 {
                    return Err(AddressError::Syntax(s.into()));
                }
                Address::Serial {
                    path: path.to_string(),
                    baud,
                }
            }
            _ => return Err(AddressError::Syntax(s.into())),
        })
    }
}

/// A UDP socket with the peers it sends to.
struct Udp {
    sock: UdpSocket,
    peers: Vec<SocketAddr>,
    /// `udpout`: only the target is a peer.
    fixed: bool,
    /// Sender of the last datagram received.
    last_from: Option<SocketAddr>,
}

enum Kind {
    Udp(Udp),
    TcpIn {
        listener: TcpListener,
        stream: Option<TcpStream>,
    },
    TcpOut {
        stream: TcpStream,
    },
    Serial {
        port: tokio_serial::SerialStream,
    },
}

/// An open connection.
pub struct Link {
    kind: Kind,
    /// Bytes that could not be sent because no peer is known yet (udpin/tcpin).
    pub unsent_no_peer: u64,
}

impl Link {
    /// Open the address (binds, listens or connects; a `tcpin` link accepts lazily).
    pub async fn open(addr: &Address) -> io::Result<Self> {
        let kind = match addr {
            Address::UdpIn(a) => Kind::Udp(Udp {
                sock: UdpSocket::bind(a).await?,
                peers: Vec::new(),
                fixed: false,
                last_from: None,
            }),
            Address::UdpOut(a) => {
                let target: SocketAddr =
                    tokio::net::lookup_host(a).await?.next().ok_or_else(|| {
                        io::Error::new(io::ErrorKind::NotFound, format!("cannot resolve {a}"))
                    })?;
                let bind = if target.is_ipv4() {
                    "0.0.0.0:0"
                } else {
                    "[::]:0"
                };
                Kind::Udp(Udp {
                    sock: UdpSocket::bind(bind).await?,
                    peers: vec![target],
                    fixed: true,
                    last_from: None,
                })
            }
            Address::TcpIn(a) => Kind::TcpIn {
                listener: TcpListener::bind(a).await?,
                stream: None,
            },
            Address::TcpOut(a) => {
                let stream = TcpStream::connect(a).await?;
                stream.set_nodelay(true)?;
                Kind::TcpOut { stream }
            }
            Address::Serial { path, baud } => {
                let port = tokio_serial::SerialStream::open(&tokio_serial::new(path, *baud))
                    .map_err(|e| io::Error::other(format!("{path}: {e}")))?;
                Kind::Serial { port }
            }
        };
        Ok(Self {
            kind,
            unsent_no_peer: 0,
        })
    }

    /// Local socket address (UDP/TCP), for tests that bind port 0.
    pub fn local_addr(&self) -> Option<SocketAddr> {
        match &self.kind {
            Kind::Udp(u) => u.sock.local_addr().ok(),
            Kind::TcpIn { listener, .. } => listener.local_addr().ok(),
            Kind::TcpOut { stream } => stream.local_addr().ok(),
            Kind::Serial { .. } => None,
        }
    }

    /// Receive some bytes (cancel-safe). Returns 0 only when a TCP peer closed; a
    /// `tcpin` link then waits for the next client on the following call.
    pub async fn recv(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match &mut self.kind {
            Kind::Udp(u) => loop {
                let (n, from) = u.sock.recv_from(buf).await?;
                if u.accept_peer(from) {
                    return Ok(n);
                }
            },
            Kind::TcpIn { listener, stream } => loop {
                match stream {
                    Some(s) => {
                        let n = s.read(buf).await?;
                        if n == 0 {
                            *stream = None;
                            return Ok(0);
                        }
                        return Ok(n);
                    }
                    None => {
                        let (s, _) = listener.accept().await?;
                        s.set_nodelay(true)?;
                        *stream = Some(s);
                    }
                }
            },
            Kind::TcpOut { stream } => stream.read(buf).await,
            Kind::Serial { port } => port.read(buf).await,
        }
    }

    /// Receive without waiting: `Ok(None)` when nothing is there (or for serial, which has
    /// no non-blocking read here; callers then fall back to [`Link::recv`]). UDP peers are
    /// recorded as in `recv`.
    pub fn try_recv(&mut self, buf: &mut [u8]) -> io::Result<Option<usize>> {
        match &mut self.kind {
            Kind::Udp(u) => loop {
                let (n, from) = match u.sock.try_recv_from(buf) {
                    Ok(v) => v,
                    Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Ok(None),
                    Err(e) => return Err(e),
                };
                if u.accept_peer(from) {
                    return Ok(Some(n));
                }
            },
            Kind::TcpIn {
                stream: Some(s), ..
            }
            | Kind::TcpOut { stream: s } => match s.try_read(buf) {
                Ok(0) => Ok(None),
                Ok(n) => Ok(Some(n)),
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => Ok(None),
                Err(e) => Err(e),
            },
            _ => Ok(None),
        }
    }

    /// The UDP socket's descriptor, for [`wait_readable`] (None for TCP and serial, where
    /// the companion does not poll).
    #[cfg(unix)]
    pub fn udp_fd(&self) -> Option<std::os::fd::RawFd> {
        use std::os::fd::AsRawFd;
        match &self.kind {
            Kind::Udp(u) => Some(u.sock.as_raw_fd()),
            _ => None,
        }
    }

    /// Whether [`Link::try_recv`] can see data on this link (UDP and TCP, not serial).
    pub fn can_try_recv(&self) -> bool {
        !matches!(
            self.kind,
            Kind::Serial { .. } | Kind::TcpIn { stream: None, .. }
        )
    }

    /// udpin only: send bytes to every peer except the sender of the last datagram
    /// (MAVLink routing between a GCS and a companion on one port, as autopilots forward).
    pub async fn forward_to_others(&mut self, bytes: &[u8]) -> io::Result<()> {
        if let Kind::Udp(u) = &mut self.kind {
            if !u.fixed {
                for p in u.peers.iter() {
                    if Some(*p) != u.last_from {
                        u.sock.send_to(bytes, *p).await?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Send bytes to the peer. With no peer yet (udpin/tcpin before anyone spoke) the bytes
    /// are dropped and counted in `unsent_no_peer`.
    pub async fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        match &mut self.kind {
            Kind::Udp(u) => {
                if u.peers.is_empty() {
                    self.unsent_no_peer += bytes.len() as u64;
                }
                for p in u.peers.iter() {
                    u.sock.send_to(bytes, *p).await?;
                }
                Ok(())
            }
            Kind::TcpIn { stream, .. } => match stream {
                Some(s) => s.write_all(bytes).await,
                None => {
                    self.unsent_no_peer += bytes.len() as u64;
                    Ok(())
                }
            },
            Kind::TcpOut { stream } => stream.write_all(bytes).await,
            Kind::Serial { port } => port.write_all(bytes).await,
        }
    }
}

impl Udp {
    /// Record the sender of a datagram: `udpout` (`fixed`) accepts only its target; `udpin`
    /// learns up to 16 peers (the oldest is forgotten). Returns whether to accept it.
    fn accept_peer(&mut self, from: SocketAddr) -> bool {
        self.last_from = Some(from);
        if self.fixed {
            return self.peers.contains(&from);
        }
        if !self.peers.contains(&from) {
            if self.peers.len() >= 16 {
                self.peers.remove(0);
            }
            self.peers.push(from);
        }
        true
    }
}

/// Block the calling thread until `fd` is readable or `timeout` has passed (nanosecond
/// timeout, `ppoll(2)`; subject to the thread's timer slack, 50 µs by default on Linux).
/// Returns whether the descriptor is readable. A zero timeout only checks. This blocks: it is
/// meant for the companion's single-task runtime, which has nothing else to run meanwhile
/// (see `companion.poll_window_us`).
#[cfg(target_os = "linux")]
pub fn wait_readable(fd: std::os::fd::RawFd, timeout: std::time::Duration) -> io::Result<bool> {
    let mut pfd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask.
    let r = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
    match r {
        n if n > 0 => Ok(pfd.revents & libc::POLLIN != 0),
        0 => Ok(false),
        _ => {
            let e = io::Error::last_os_error();
            if e.kind() == io::ErrorKind::Interrupted {
                Ok(false)
            } else {
                Err(e)
            }
        }
    }
}

/// Other systems: no precise wait; report "not readable" at once (the caller then spins or
/// falls back to its ordinary receive).
#[cfg(all(unix, not(target_os = "linux")))]
pub fn wait_readable(_fd: std::os::fd::RawFd, _timeout: std::time::Duration) -> io::Result<bool> {
    Ok(false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_addresses() {
        assert_eq!(
            "udpin:0.0.0.0:14550".parse::<Address>().unwrap(),
            Address::UdpIn("0.0.0.0:14550".into())
        );
        assert_eq!(
            "serial:/dev/ttyUSB0:57600".parse::<Address>().unwrap(),
            Address::Serial {
                path: "/dev/ttyUSB0".into(),
                baud: 57600
            }
        );
        assert!("udp:1.2.3.4:5".parse::<Address>().is_err());
        assert!("tcpout:localhost:notaport".parse::<Address>().is_err());
        assert!("serial:/dev/x".parse::<Address>().is_err());
    }
}
