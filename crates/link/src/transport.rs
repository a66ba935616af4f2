//! Transports behind one type, chosen by an address string:
//!
//! | address | meaning |
//! |---|---|
//! | `udpin:HOST:PORT` | bind and listen; sends go to every peer heard from (at most 16) |
//! | `udpout:HOST:PORT` | send to HOST:PORT from an ephemeral port; receive its replies |
//! | `tcpin:HOST:PORT` | listen and serve one client at a time; when it leaves, accept the next |
//! | `tcpout:HOST:PORT` | connect to a TCP server; reconnect when the connection is lost |
//! | `serial:PATH:BAUD` | serial port (tokio-serial), e.g. `serial:/dev/ttyACM0:921600`; reopened when lost |
//!
//! Bytes in, bytes out; framing is [`super::frame`]'s job ([`Link::framing`] says which kind).
//!
//! Lost connections: a stream link (`tcpout`, `serial`) that sees EOF, a reset or an I/O error
//! reconnects by itself with backoff (`stream.rs`: [`BACKOFF_MIN`] doubling to
//! [`BACKOFF_MAX`], [`CONNECT_TIMEOUT`] per attempt); a `tcpin` link accepts the next client.
//! Each loss and each recovery is logged, counted in [`LinkStats`] and queued as a
//! [`LinkEvent`] for the caller ([`Link::take_event`]). While down, `recv` waits (never spins)
//! and `send` drops the bytes (counted). The initial open still fails at once (a wrong address
//! is an error, not a loss). UDP has no connection: a peer that goes silent is found by the
//! companion's stale-telemetry check.

mod stream;

pub use stream::{BACKOFF_MAX, BACKOFF_MIN, CONNECT_TIMEOUT};

use super::frame::Framing;
use std::io;
use std::net::SocketAddr;
use stream::{Events, Healing, Opener};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream, UdpSocket};

/// A change of a connection's state, for the caller to report.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkEvent {
    /// The connection (or the `tcpin` client) was lost; `reason` as the system gave it.
    Lost { reason: String },
    /// A connection is back after `down_s` seconds, at the `attempts`-th attempt (0 for a
    /// `tcpin` client accepted).
    Restored { down_s: f64, attempts: u32 },
}

/// What a link's connection went through.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct LinkStats {
    /// Connections (or `tcpin` clients) lost: EOF, reset, I/O error.
    pub disconnects: u64,
    /// Connections restored (or new `tcpin` clients after a loss).
    pub reconnects: u64,
    /// Reconnection attempts that failed.
    pub connect_failures: u64,
    /// Bytes not sent because the connection was down.
    pub unsent_link_down_bytes: u64,
}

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
        /// When the last client left (None before the first, or while one is served).
        lost_at: Option<std::time::Instant>,
    },
    TcpOut(Healing<TcpStream>),
    Serial(Healing<tokio_serial::SerialStream>),
}

/// An open connection.
pub struct Link {
    kind: Kind,
    /// Bytes that could not be sent because no peer is known yet (udpin/tcpin).
    pub unsent_no_peer: u64,
    events: Events,
}

/// Connect to a TCP server (no Nagle delay).
async fn tcp_connect(a: String) -> io::Result<TcpStream> {
    let stream = TcpStream::connect(a).await?;
    stream.set_nodelay(true)?;
    Ok(stream)
}

fn serial_open(path: &str, baud: u32) -> io::Result<tokio_serial::SerialStream> {
    tokio_serial::SerialStream::open(&tokio_serial::new(path, baud))
        .map_err(|e| io::Error::other(format!("{path}: {e}")))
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
                lost_at: None,
            },
            Address::TcpOut(a) => {
                let stream = tcp_connect(a.clone()).await?;
                let what = format!("tcpout:{a}");
                let a = a.clone();
                let open: Opener<TcpStream> = Box::new(move || Box::pin(tcp_connect(a.clone())));
                Kind::TcpOut(Healing::new(what, stream, open))
            }
            Address::Serial { path, baud } => {
                let port = serial_open(path, *baud)?;
                let (p, b) = (path.clone(), *baud);
                let open: Opener<tokio_serial::SerialStream> = Box::new(move || {
                    let r = serial_open(&p, b);
                    Box::pin(async move { r })
                });
                Kind::Serial(Healing::new(format!("serial:{path}"), port, open))
            }
        };
        Ok(Self {
            kind,
            unsent_no_peer: 0,
            events: Events::default(),
        })
    }

    /// How this transport delimits its bytes: datagrams (UDP) or a stream (TCP, serial).
    pub fn framing(&self) -> Framing {
        match self.kind {
            Kind::Udp(_) => Framing::Datagram,
            _ => Framing::Stream,
        }
    }

    /// The connection's counters so far.
    pub fn stats(&self) -> LinkStats {
        self.events.stats
    }

    /// The oldest connection event not yet taken (at most 16 are held).
    pub fn take_event(&mut self) -> Option<LinkEvent> {
        self.events.take()
    }

    /// Local socket address (UDP/TCP), for tests that bind port 0.
    pub fn local_addr(&self) -> Option<SocketAddr> {
        match &self.kind {
            Kind::Udp(u) => u.sock.local_addr().ok(),
            Kind::TcpIn { listener, .. } => listener.local_addr().ok(),
            Kind::TcpOut(h) => h.conn().and_then(|s| s.local_addr().ok()),
            Kind::Serial(_) => None,
        }
    }

    /// Receive some bytes (cancel-safe; never 0). A lost stream connection is reopened and a
    /// `tcpin` link waits for its next client meanwhile (see the module doc); errors come
    /// only from UDP sockets and from `accept`.
    pub async fn recv(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let ev = &mut self.events;
        match &mut self.kind {
            Kind::Udp(u) => loop {
                let (n, from) = u.sock.recv_from(buf).await?;
                if u.accept_peer(from) {
                    return Ok(n);
                }
            },
            Kind::TcpIn {
                listener,
                stream,
                lost_at,
            } => loop {
                match stream {
                    Some(s) => {
                        let reason = match s.read(buf).await {
                            Ok(0) => "client closed the connection (EOF)".to_string(),
                            Ok(n) => return Ok(n),
                            Err(e) => e.to_string(),
                        };
                        *stream = None;
                        *lost_at = Some(std::time::Instant::now());
                        ev.lost("tcpin client", reason);
                    }
                    None => {
                        let (s, peer) = listener.accept().await?;
                        s.set_nodelay(true)?;
                        *stream = Some(s);
                        match lost_at.take() {
                            Some(t) => ev.restored(&peer.to_string(), t.elapsed().as_secs_f64(), 0),
                            None => tracing::info!("tcpin: client {peer} connected"),
                        }
                    }
                }
            },
            Kind::TcpOut(h) => Ok(h.recv(buf, ev).await),
            Kind::Serial(h) => Ok(h.recv(buf, ev).await),
        }
    }

    /// Receive without waiting: `Ok(None)` when nothing is there (or for serial, which has
    /// no non-blocking read here; callers then fall back to [`Link::recv`]). UDP peers are
    /// recorded as in `recv`; a TCP close or reset seen here is handled as in `recv`.
    pub fn try_recv(&mut self, buf: &mut [u8]) -> io::Result<Option<usize>> {
        let ev = &mut self.events;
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
                stream, lost_at, ..
            } => {
                let Some(s) = stream.as_mut() else {
                    return Ok(None);
                };
                let reason = match s.try_read(buf) {
                    Ok(0) => "client closed the connection (EOF)".to_string(),
                    Ok(n) => return Ok(Some(n)),
                    Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Ok(None),
                    Err(e) => e.to_string(),
                };
                *stream = None;
                *lost_at = Some(std::time::Instant::now());
                ev.lost("tcpin client", reason);
                Ok(None)
            }
            Kind::TcpOut(h) => Ok(h.try_recv(buf, ev)),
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
        match &self.kind {
            Kind::Udp(_) => true,
            Kind::TcpIn { stream, .. } => stream.is_some(),
            Kind::TcpOut(h) => h.is_up(),
            Kind::Serial(_) => false,
        }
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
            Kind::TcpOut(h) => h.send(bytes, &mut self.events).await,
            Kind::Serial(h) => h.send(bytes, &mut self.events).await,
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
