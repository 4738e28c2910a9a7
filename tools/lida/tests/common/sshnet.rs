//! Three network namespaces for the tests of `lida launch` over ssh: a router `<tag>r` running
//! `zenohd` (logins and the ACL of `examples/zenoh/router.json5`), host A `<tag>a` where the
//! launcher runs, host B `<tag>b` running `sshd` from a config, host key and authorized key
//! made here. A and B reach each other and the router through R, which forwards. Nothing of
//! the machine's own ssh set-up is read or written: the client uses a config of its own (`ssh
//! -F`, given to the launcher in `LIDA_SSH_COMMAND`), its own key and known-hosts file. The
//! namespaces and every process are removed at the end, also when the test fails.

use super::logins::Logins;
use super::{ip, root};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// Sets of namespaces made by this test process (each set's names must be unique).
static SETS: AtomicU32 = AtomicU32::new(0);

/// The router's address (on its link to A; B reaches it through R too).
pub const ROUTER: &str = "10.197.0.1";
/// Host B's address, where sshd listens.
pub const HOST_B: &str = "10.196.0.2";
/// The ssh_config alias of host B (what the placement's `ssh` says).
pub const B_ALIAS: &str = "agent-b";

/// The namespaces, the files of their ssh set-up and the processes started in them.
pub struct SshNet {
    pub r: String,
    pub a: String,
    pub b: String,
    /// Keys, configs, logs.
    pub dir: tempfile::TempDir,
    pub logins: Logins,
    /// `zenohd` first, then sshd, then whatever the test starts.
    pub children: Vec<Child>,
    /// sshd's pid (the daemon, parent of every session's processes).
    pub sshd: u32,
}

/// `ip netns exec NS PROGRAM ARGS` as a command, from the repository root.
pub fn in_ns(ns: &str, program: &str) -> Command {
    let mut c = Command::new("ip");
    c.args(["netns", "exec", ns, program]).current_dir(root());
    c
}

impl SshNet {
    /// Makes the namespaces and links, starts `zenohd` in R and sshd in B.
    pub fn new() -> Self {
        let id = std::process::id() % 10_000 * 10 + SETS.fetch_add(1, Ordering::Relaxed);
        let tag = format!("ls{id}");
        let [r, a, b] = ["r", "a", "b"].map(|s| format!("{tag}{s}"));
        for ns in [&r, &a, &b] {
            ip(&["netns", "add", ns]);
            ip(&["-n", ns, "link", "set", "lo", "up"]);
        }
        // R-A on 10.197.0.0/24, R-B on 10.196.0.0/24; R forwards between them.
        for (host, net) in [(&a, "10.197.0"), (&b, "10.196.0")] {
            let (vr, vh) = (format!("{host}r"), format!("{host}h"));
            ip(&["link", "add", &vr, "type", "veth", "peer", "name", &vh]);
            ip(&["link", "set", &vr, "netns", &r]);
            ip(&["link", "set", &vh, "netns", host]);
            ip(&["-n", &r, "addr", "add", &format!("{net}.1/24"), "dev", &vr]);
            ip(&[
                "-n",
                host,
                "addr",
                "add",
                &format!("{net}.2/24"),
                "dev",
                &vh,
            ]);
            ip(&["-n", &r, "link", "set", &vr, "up"]);
            ip(&["-n", host, "link", "set", &vh, "up"]);
            ip(&[
                "-n",
                host,
                "route",
                "add",
                "default",
                "via",
                &format!("{net}.1"),
            ]);
        }
        let forward = in_ns(&r, "sysctl")
            .args(["-qw", "net.ipv4.ip_forward=1"])
            .status()
            .unwrap();
        assert!(forward.success(), "forwarding in the router's namespace");
        let dir = tempfile::tempdir().unwrap();
        let logins = Logins::write(dir.path());
        let mut net = Self {
            r,
            a,
            b,
            dir,
            logins,
            children: Vec::new(),
            sshd: 0,
        };
        net.start_router();
        net.start_sshd();
        net
    }

    /// The router's endpoint, for A and B alike.
    pub fn router(&self) -> String {
        format!("tcp/{ROUTER}:7447")
    }

    fn start_router(&mut self) {
        let users = self.logins.users.display().to_string();
        let child = in_ns(&self.r, "zenohd")
            .args(["-c", "examples/zenoh/router.json5"])
            .arg(format!(
                "--cfg=transport/auth/usrpwd/dictionary_file:{users:?}"
            ))
            .arg(format!("--cfg=listen/endpoints:[{:?}]", self.router()))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("zenohd is on the PATH");
        self.children.push(child);
        wait_for_port(&self.a, ROUTER, 7447);
    }

    /// A file in the test's folder.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn start_sshd(&mut self) {
        for key in ["host_key", "id_ed25519"] {
            let out = Command::new("ssh-keygen")
                .args(["-q", "-t", "ed25519", "-N", "", "-C", "lida-test", "-f"])
                .arg(self.file(key))
                .output()
                .expect("ssh-keygen (openssh-client) is installed");
            assert!(out.status.success(), "ssh-keygen: {out:?}");
        }
        let public = |key: &str| std::fs::read_to_string(self.file(&format!("{key}.pub"))).unwrap();
        std::fs::write(self.file("authorized_keys"), public("id_ed25519")).unwrap();
        std::fs::write(
            self.file("known_hosts"),
            format!("{HOST_B} {}", public("host_key")),
        )
        .unwrap();
        let d = |name: &str| self.file(name).display().to_string();
        let sshd_config = format!(
            "Port 22\nListenAddress {HOST_B}\nHostKey {}\nAuthorizedKeysFile {}\nPidFile {}\n\
             StrictModes no\nPasswordAuthentication no\nKbdInteractiveAuthentication no\n\
             UsePAM no\nPermitRootLogin prohibit-password\n",
            d("host_key"),
            d("authorized_keys"),
            d("sshd.pid")
        );
        std::fs::write(self.file("sshd_config"), sshd_config).unwrap();
        let ssh_config = format!(
            "Host {B_ALIAS}\n  HostName {HOST_B}\n  User root\n  IdentityFile {}\n  \
             IdentitiesOnly yes\n  UserKnownHostsFile {}\n  GlobalKnownHostsFile /dev/null\n  \
             StrictHostKeyChecking yes\n",
            d("id_ed25519"),
            d("known_hosts")
        );
        std::fs::write(self.file("ssh_config"), ssh_config).unwrap();
        // Privilege separation needs its folder (the package makes it at boot only).
        std::fs::create_dir_all("/run/sshd").unwrap();
        let log = std::fs::File::create(self.file("sshd.log")).unwrap();
        let child = in_ns(&self.b, "/usr/sbin/sshd")
            .args(["-D", "-e", "-f"])
            .arg(self.file("sshd_config"))
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .expect("sshd (openssh-server) is installed");
        self.sshd = child.id();
        self.children.push(child);
        wait_for_port(&self.a, HOST_B, 22);
    }

    /// The ssh command the launcher is to use (`LIDA_SSH_COMMAND`).
    pub fn ssh_command(&self) -> String {
        format!("ssh -F {}", self.file("ssh_config").display())
    }

    /// A placement with the environment on A and every agent module on B, reached over ssh
    /// with the `lida` binary `lida` and B's work folder the test's.
    pub fn placement(&self, lida: &Path) -> PathBuf {
        let text = format!(
            "[[process]]\ncomponents = [\"environment\"]\n\n[[process]]\ncomponents = \
             [\"sensory_memory\", \"pam\", \"csm\", \"attention\", \"global_workspace\", \
             \"procedural_memory\", \"action_selection\", \"sms\"]\nhost = \"agent-host\"\n\n\
             [hosts.agent-host]\nssh = \"{B_ALIAS}\"\nlida = {:?}\nworkdir = {:?}\n",
            lida.display().to_string(),
            self.dir.path().display().to_string()
        );
        let path = self.file("ssh_hosts.toml");
        std::fs::write(&path, text).unwrap();
        path
    }

    /// `lida launch` on A with `args`, through the router as user `lida`, over ssh.
    pub fn launch(&mut self, args: &[String]) -> &mut Child {
        let child = in_ns(&self.a, env!("CARGO_BIN_EXE_lida"))
            .arg("launch")
            .args(["--connect", &self.router(), "--zenoh-config"])
            .arg(&self.logins.lida)
            .args(args)
            .env("RUST_LOG", "error")
            .env("LIDA_SSH_COMMAND", self.ssh_command())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        self.children.push(child);
        self.children.last_mut().unwrap()
    }

    /// The pids of sshd's session processes: every descendant of the daemon whose name starts
    /// with `sshd` (not the commands they run).
    pub fn sshd_sessions(&self) -> Vec<u32> {
        let mut found = Vec::new();
        let mut parents = vec![self.sshd];
        while let Some(parent) = parents.pop() {
            for (pid, ppid, name) in processes() {
                if ppid == parent {
                    parents.push(pid);
                    if name.starts_with("sshd") {
                        found.push(pid);
                    }
                }
            }
        }
        found
    }
}

/// Every process: (pid, parent pid, name).
fn processes() -> Vec<(u32, u32, String)> {
    let mut all = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else {
            continue;
        };
        // `pid (name) state ppid ...`: the name may hold spaces and parentheses.
        let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
            continue;
        };
        let name = stat[open + 1..close].to_owned();
        let ppid = stat[close + 1..]
            .split_whitespace()
            .nth(1)
            .and_then(|p| p.parse().ok())
            .unwrap_or(0);
        all.push((pid, ppid, name));
    }
    all
}

/// Waits until something listens on `address:port`, as seen from namespace `ns`.
pub fn wait_for_port(ns: &str, address: &str, port: u16) {
    let deadline = Instant::now() + Duration::from_secs(30);
    let probe = format!("exec 3<>/dev/tcp/{address}/{port}");
    while !in_ns(ns, "bash")
        .args(["-c", &probe])
        .stderr(Stdio::null())
        .status()
        .unwrap()
        .success()
    {
        assert!(
            Instant::now() < deadline,
            "nothing listens on {address}:{port}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

impl Drop for SshNet {
    fn drop(&mut self) {
        for child in self.children.iter_mut().rev() {
            let _ = child.kill();
            let _ = child.wait();
        }
        for ns in [&self.a, &self.b, &self.r] {
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}
