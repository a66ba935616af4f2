//! A stream connection that heals (`tcpout`, `serial`), and the record of link events.
//!
//! [`Healing`] holds one connection. When the peer closes it (EOF), resets it (RST) or a
//! read or write fails, the connection is dropped, the loss is logged (warn), counted and
//! queued as a [`LinkEvent::Lost`], and it is reopened with backoff: the first attempt
//! [`BACKOFF_MIN`] after the loss, each failure doubling the wait up to [`BACKOFF_MAX`]; a
//! connection that delivered data resets the wait to [`BACKOFF_MIN`] (so a peer that accepts
//! and at once closes is retried ever more slowly, never in a loop). An attempt gives up after
//! [`CONNECT_TIMEOUT`]. When it succeeds a [`LinkEvent::Restored`] is queued (info log).
//!
//! No busy loop: while down, `recv` sleeps until the next attempt and then awaits the attempt,
//! which runs as its own task so that a caller's `select!` cancelling `recv` (every tick) can
//! neither restart nor abandon it. `recv` is cancel-safe; it never returns 0 and never fails.

use super::{LinkEvent, LinkStats};
use std::collections::VecDeque;
use std::future::Future;
use std::io;
use std::pin::Pin;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::task::JoinHandle;
use tokio::time::{Duration, Instant};

/// Wait before the first reconnection attempt after a loss (s: 0.1).
pub const BACKOFF_MIN: Duration = Duration::from_millis(100);
/// Longest wait between two reconnection attempts (s: 1; doubling from [`BACKOFF_MIN`]), so a
/// peer that comes back is found again within about a second.
pub const BACKOFF_MAX: Duration = Duration::from_secs(1);
/// Longest time one connection attempt may take (s: 2), e.g. a SYN to a host that is gone.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(2);
/// Link events held for the caller before the oldest is dropped (they are counted anyway).
const EVENTS_CAP: usize = 16;

/// Opens the connection again (a future that a task can run).
pub(super) type Opener<S> =
    Box<dyn Fn() -> Pin<Box<dyn Future<Output = io::Result<S>> + Send>> + Send + Sync>;

/// The link's counters and its queue of events for the caller.
#[derive(Debug, Default)]
pub(super) struct Events {
    pub stats: LinkStats,
    queue: VecDeque<LinkEvent>,
}

impl Events {
    fn push(&mut self, e: LinkEvent) {
        if self.queue.len() >= EVENTS_CAP {
            self.queue.pop_front();
        }
        self.queue.push_back(e);
    }

    /// The connection to `what` was lost.
    pub fn lost(&mut self, what: &str, reason: String) {
        tracing::warn!("link {what} lost: {reason}; reconnecting");
        self.stats.disconnects += 1;
        self.push(LinkEvent::Lost { reason });
    }

    /// The connection to `what` is back after `down_s` and `attempts` attempts.
    pub fn restored(&mut self, what: &str, down_s: f64, attempts: u32) {
        tracing::info!("link {what} back after {down_s:.2} s ({attempts} attempts)");
        self.stats.reconnects += 1;
        self.push(LinkEvent::Restored { down_s, attempts });
    }

    pub fn take(&mut self) -> Option<LinkEvent> {
        self.queue.pop_front()
    }
}

/// A stream connection that is reopened when lost (see the module doc).
pub(super) struct Healing<S: Send + 'static> {
    /// The address, for logs.
    what: String,
    conn: Option<S>,
    /// The connection has delivered data (the backoff is reset).
    proven: bool,
    delay: Duration,
    next_try: Instant,
    down_since: Instant,
    attempts: u32,
    pending: Option<JoinHandle<io::Result<S>>>,
    open: Opener<S>,
}

impl<S: AsyncRead + AsyncWrite + Unpin + Send + 'static> Healing<S> {
    /// A healing connection around `conn`, just opened by `open`.
    pub fn new(what: String, conn: S, open: Opener<S>) -> Self {
        Self {
            what,
            conn: Some(conn),
            proven: false,
            delay: BACKOFF_MIN,
            next_try: Instant::now(),
            down_since: Instant::now(),
            attempts: 0,
            pending: None,
            open,
        }
    }

    pub fn conn(&self) -> Option<&S> {
        self.conn.as_ref()
    }

    pub fn is_up(&self) -> bool {
        self.conn.is_some()
    }

    /// Some bytes (n > 0), reconnecting first when the connection is down.
    pub async fn recv(&mut self, buf: &mut [u8], ev: &mut Events) -> usize {
        loop {
            match &mut self.conn {
                Some(s) => match s.read(buf).await {
                    Ok(0) => self.lose("closed by the peer (EOF)".into(), ev),
                    Ok(n) => {
                        self.on_data();
                        return n;
                    }
                    Err(e) => self.lose(e.to_string(), ev),
                },
                None => self.reconnect(ev).await,
            }
        }
    }

    fn on_data(&mut self) {
        if !self.proven {
            self.proven = true;
            self.delay = BACKOFF_MIN;
        }
    }

    /// Write all of `bytes`; a failure loses the connection (and is returned). While down the
    /// bytes are dropped, counted, and `NotConnected` is returned.
    pub async fn send(&mut self, bytes: &[u8], ev: &mut Events) -> io::Result<()> {
        let Some(s) = &mut self.conn else {
            ev.stats.unsent_link_down_bytes += bytes.len() as u64;
            return Err(io::ErrorKind::NotConnected.into());
        };
        match s.write_all(bytes).await {
            Ok(()) => Ok(()),
            Err(e) => {
                self.lose(format!("write: {e}"), ev);
                Err(e)
            }
        }
    }

    /// Drop the connection and schedule the first attempt.
    pub fn lose(&mut self, reason: String, ev: &mut Events) {
        self.conn = None;
        let now = Instant::now();
        self.down_since = now;
        self.attempts = 0;
        self.next_try = now + self.delay;
        ev.lost(&self.what, reason);
    }

    /// One reconnection attempt, after waiting for its time.
    async fn reconnect(&mut self, ev: &mut Events) {
        if self.pending.is_none() {
            tokio::time::sleep_until(self.next_try).await;
            let attempt = (self.open)();
            self.pending = Some(tokio::spawn(async move {
                tokio::time::timeout(CONNECT_TIMEOUT, attempt)
                    .await
                    .unwrap_or_else(|_| Err(io::ErrorKind::TimedOut.into()))
            }));
        }
        let Some(handle) = self.pending.as_mut() else {
            return;
        };
        let r = handle.await;
        self.pending = None;
        self.attempts += 1;
        let err = match r {
            Ok(Ok(s)) => {
                self.conn = Some(s);
                self.proven = false;
                let down_s = self.down_since.elapsed().as_secs_f64();
                ev.restored(&self.what, down_s, self.attempts);
                return;
            }
            Ok(Err(e)) => e.to_string(),
            Err(e) => e.to_string(),
        };
        ev.stats.connect_failures += 1;
        self.delay = (self.delay * 2).min(BACKOFF_MAX);
        self.next_try = Instant::now() + self.delay;
        tracing::debug!(
            "link {}: attempt {} failed ({err}); next in {:.1} s",
            self.what,
            self.attempts,
            self.delay.as_secs_f64()
        );
    }
}

impl Healing<tokio::net::TcpStream> {
    /// Receive without waiting: `None` when nothing is there or the connection is down (a
    /// close or reset seen here loses the connection; `recv` then reconnects).
    pub fn try_recv(&mut self, buf: &mut [u8], ev: &mut Events) -> Option<usize> {
        let s = self.conn.as_mut()?;
        match s.try_read(buf) {
            Ok(0) => self.lose("closed by the peer (EOF)".into(), ev),
            Ok(n) => {
                self.on_data();
                return Some(n);
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
            Err(e) => self.lose(e.to_string(), ev),
        }
        None
    }
}

impl<S: Send + 'static> Drop for Healing<S> {
    fn drop(&mut self) {
        if let Some(h) = self.pending.take() {
            h.abort();
        }
    }
}
