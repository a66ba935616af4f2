//! Fixtures shared by the integration tests: the `mavftc` binary, scratch directories, free
//! loopback ports and a single-threaded async runtime. Each test file includes this module
//! with `mod common;` and uses the part it needs.
#![allow(dead_code)]

pub mod fake_ap;

use std::path::PathBuf;
use std::process::Command;

/// Path of the `mavftc` binary built for these tests.
pub const BIN: &str = env!("CARGO_BIN_EXE_mavftc");

/// A command running the `mavftc` binary.
pub fn mavftc() -> Command {
    Command::new(BIN)
}

/// `<temp>/mavftc-<name>-<pid>`, created (existing content kept).
pub fn scratch_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mavftc-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `<temp>/mavftc-<name>-<pid>`, removed if present and not created (for outputs the binary
/// creates).
pub fn fresh_path(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mavftc-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A UDP port on 127.0.0.1 that was free a moment ago.
pub fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A TCP port on 127.0.0.1 that was free a moment ago.
pub fn free_tcp_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A current-thread tokio runtime with I/O and timers.
pub fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap()
}
