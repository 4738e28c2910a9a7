//! Helpers the `lida` binary's end-to-end tests share: where the checkout is, the binary as a
//! command, fresh run ids and free loopback endpoints (so parallel tests never collide).

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The `lida` binary, run from the repository root, logging errors only.
pub fn lida() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lida"));
    c.current_dir(root()).env("RUST_LOG", "error");
    c
}

/// A run id no other test uses.
pub fn run_id(tag: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    format!("t{}-{tag}-{nanos:x}", std::process::id())
}

/// A loopback TCP endpoint on a port that was free a moment ago.
pub fn free_endpoint() -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    format!("tcp/127.0.0.1:{}", l.local_addr().unwrap().port())
}
