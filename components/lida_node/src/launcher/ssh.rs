//! Processes on other hosts, started through the system's OpenSSH client: `BatchMode=yes`
//! (never a prompt), the user's own keys, agent and ssh_config, one shared connection per host
//! (`ControlMaster`, its socket in a folder of the run, closed at the end). Before anything
//! starts there, the remote `lida --version` (version and git revision) must be this build's.
//! Each remote node is given its run on its standard input ([`ShippedRun`]), which then stays
//! open: when the session closes, the node sees its end and exits. Its standard output and
//! error come back line by line, prefixed `host/components`.
//!
//! `LIDA_SSH_COMMAND` replaces `ssh` (split like a shell would, as git's `GIT_SSH_COMMAND`),
//! e.g. `ssh -F /path/to/ssh_config` for a config of its own.
//!
//! [`ShippedRun`]: crate::shipped::ShippedRun

use super::{LaunchError, LaunchOptions};
use crate::shipped::ShippedRun;
use lida_config::HostConfig;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, Command, Output, Stdio};
use std::thread::JoinHandle;

/// The environment variable that replaces the `ssh` command.
pub const SSH_COMMAND_VAR: &str = "LIDA_SSH_COMMAND";

/// The remote binary when a host's entry names none: `lida` on the remote PATH.
const DEFAULT_LIDA: &str = "lida";

/// The ssh connections of `options`' placement, each opened and its `lida` checked to be this
/// build (`None` when no process runs on a host with an ssh entry). Their nodes will connect
/// to `endpoint`, which must not be this host's loopback.
pub(super) fn connect(
    options: &LaunchOptions,
    endpoint: &str,
) -> Result<Option<SshHosts>, LaunchError> {
    let placement = &options.placement;
    let Some(first) = placement.hosts.keys().next() else {
        return Ok(None);
    };
    if is_loopback(endpoint) {
        return Err(LaunchError::Remote {
            host: first.clone(),
            reason: format!(
                "its nodes cannot reach the router at {endpoint}, this host's loopback: \
                 `--listen tcp/<this host's address>:7447`, or `--connect` a router both reach"
            ),
        });
    }
    let shipped = ShippedRun::read(
        &options.agent,
        &options.world,
        options.graph_file.as_deref(),
        options.zenoh_config.as_deref(),
    )
    .map_err(|e| LaunchError::Remote {
        host: first.clone(),
        reason: format!("cannot ship the run: {e}"),
    })?;
    let run = options.protocol.run_id.as_str();
    let hosts = SshHosts::new(run, placement.hosts.iter(), shipped.to_line())?;
    let local = Command::new(&options.exe)
        .arg("--version")
        .output()
        .map_err(|e| LaunchError::Spawn {
            what: "this lida, for its version".into(),
            command: format!("{} --version", options.exe.display()),
            dir: String::from("."),
            reason: e.to_string(),
        })?;
    let local = String::from_utf8_lossy(&local.stdout).into_owned();
    for host in placement.hosts.keys() {
        hosts.check_version(host, &local)?;
    }
    Ok(Some(hosts))
}

/// Whether `endpoint` (`tcp/ADDRESS:PORT`) is on the loopback interface.
fn is_loopback(endpoint: &str) -> bool {
    let address = endpoint.split_once('/').map_or(endpoint, |(_, a)| a);
    let host = address.rsplit_once(':').map_or(address, |(h, _)| h);
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// The ssh connections of one launch, by host name.
pub(super) struct SshHosts {
    /// `ssh` and the options the user gave it in [`SSH_COMMAND_VAR`].
    program: Vec<String>,
    /// The control sockets' folder.
    dir: tempfile::TempDir,
    /// Each host's entry, with its control socket's name in `dir`.
    hosts: BTreeMap<String, (String, HostConfig)>,
    /// The run every remote node is given on its standard input (one line).
    line: String,
}

impl SshHosts {
    /// The connections to `hosts` for `run` (none is opened yet), shipping `line`.
    pub(super) fn new<'a>(
        run: &str,
        hosts: impl Iterator<Item = (&'a String, &'a HostConfig)>,
        line: String,
    ) -> Result<Self, LaunchError> {
        let program = match std::env::var(SSH_COMMAND_VAR) {
            Ok(text) if !text.trim().is_empty() => {
                shlex::split(&text).ok_or_else(|| LaunchError::Remote {
                    host: "(all)".into(),
                    reason: format!("{SSH_COMMAND_VAR} `{text}` does not split into words"),
                })?
            }
            _ => vec!["ssh".to_owned()],
        };
        let dir = tempfile::Builder::new()
            .prefix(&format!("lida-ssh-{run}-"))
            .tempdir()
            .map_err(|e| LaunchError::Remote {
                host: "(all)".into(),
                reason: format!("cannot make a folder for the ssh control sockets: {e}"),
            })?;
        let hosts = hosts
            .enumerate()
            .map(|(i, (name, host))| (name.clone(), (i.to_string(), host.clone())))
            .collect();
        Ok(Self {
            program,
            dir,
            hosts,
            line,
        })
    }

    /// `ssh` with the launch's options for `host` and its destination, ready for the remote
    /// command.
    fn command(&self, host: &str) -> Result<(Command, &HostConfig), LaunchError> {
        let (socket, entry) = self.hosts.get(host).ok_or_else(|| LaunchError::Remote {
            host: host.into(),
            reason: "no [hosts] entry".into(),
        })?;
        let mut command = Command::new(&self.program[0]);
        command.args(&self.program[1..]);
        // A process group of its own: Ctrl-C at the terminal reaches the launcher, which stops
        // the remote nodes through the run, rather than cutting their sessions.
        std::os::unix::process::CommandExt::process_group(&mut command, 0);
        let control = self.dir.path().join(socket);
        let options = [
            "BatchMode=yes".to_owned(),
            "ControlMaster=auto".into(),
            format!("ControlPath={}", control.display()),
            // The shared connection outlives a launcher killed outright by a minute at most.
            "ControlPersist=60".into(),
        ];
        for option in options {
            command.args(["-o", &option]);
        }
        command.arg("-T").arg(&entry.ssh);
        Ok((command, entry))
    }

    /// The command line the remote shell runs: `lida ARGS` in the host's workdir.
    fn remote_line(entry: &HostConfig, args: &[&str]) -> Result<String, LaunchError> {
        let lida = entry.lida.as_deref().unwrap_or(DEFAULT_LIDA);
        let quote = |words: &[&str]| {
            shlex::try_join(words.iter().copied()).map_err(|e| LaunchError::Remote {
                host: entry.ssh.clone(),
                reason: format!("cannot quote {words:?}: {e}"),
            })
        };
        let run = quote(&[&["exec", lida][..], args].concat())?;
        Ok(match &entry.workdir {
            Some(dir) => format!("cd {} && {run}", quote(&[dir])?),
            None => run,
        })
    }

    /// Opens `host`'s shared connection by asking its `lida --version`, and refuses a build
    /// other than `local` (this launcher's `lida --version`), naming both.
    pub(super) fn check_version(&self, host: &str, local: &str) -> Result<(), LaunchError> {
        let (mut command, entry) = self.command(host)?;
        command.arg(Self::remote_line(entry, &["--version"])?);
        let out = command
            .stdin(Stdio::null())
            .output()
            .map_err(|e| self.spawn_error(host, e))?;
        let lida = entry.lida.as_deref().unwrap_or(DEFAULT_LIDA);
        if !out.status.success() {
            return Err(LaunchError::Remote {
                host: host.into(),
                reason: unreachable_reason(&entry.ssh, lida, &out),
            });
        }
        let remote = String::from_utf8_lossy(&out.stdout).trim().to_owned();
        if remote != local.trim() {
            return Err(LaunchError::VersionMismatch {
                host: host.into(),
                remote: format!("{remote} ({lida})"),
                local: local.trim().to_owned(),
            });
        }
        Ok(())
    }

    /// Starts `lida ARGS` on `host` over its shared connection, writes the shipped run (or
    /// `line`, the run of an external component) to its standard input (kept open: the
    /// node's end of the session) and streams its output back prefixed `host/label` (on the
    /// threads returned, which end with the session).
    pub(super) fn spawn(
        &self,
        host: &str,
        label: &str,
        args: &[String],
        line: Option<&str>,
    ) -> Result<(Child, Vec<JoinHandle<()>>), LaunchError> {
        let (mut command, entry) = self.command(host)?;
        let words: Vec<&str> = args.iter().map(String::as_str).collect();
        command.arg(Self::remote_line(entry, &words)?);
        let mut child = command
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| self.spawn_error(host, e))?;
        let prefix = format!("{host}/{label}");
        let mut streams = Vec::with_capacity(2);
        if let Some(out) = child.stdout.take() {
            streams.push(stream(prefix.clone(), out));
        }
        if let Some(err) = child.stderr.take() {
            streams.push(stream(prefix, err));
        }
        if let Some(stdin) = child.stdin.as_mut()
            && let Err(e) = stdin.write_all(line.unwrap_or(&self.line).as_bytes())
        {
            let _ = child.kill();
            let _ = child.wait();
            return Err(LaunchError::Remote {
                host: host.into(),
                reason: format!("cannot send the run to `{label}`: {e}"),
            });
        }
        Ok((child, streams))
    }

    fn spawn_error(&self, host: &str, e: std::io::Error) -> LaunchError {
        LaunchError::Spawn {
            what: format!("ssh to host `{host}`"),
            command: self.program.join(" "),
            dir: String::from("."),
            reason: e.to_string(),
        }
    }
}

impl Drop for SshHosts {
    /// Closes every shared connection (`ssh -O exit`).
    fn drop(&mut self) {
        for (name, (socket, entry)) in &self.hosts {
            let control = self.dir.path().join(socket);
            if !control.exists() {
                continue;
            }
            let status = Command::new(&self.program[0])
                .args(&self.program[1..])
                .args(["-o", &format!("ControlPath={}", control.display())])
                .args(["-O", "exit", &entry.ssh])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status();
            if !status.is_ok_and(|s| s.success()) {
                tracing::warn!("could not close the ssh connection to `{name}`");
            }
        }
    }
}

/// Why `ssh DEST lida --version` failed, from its status and standard error.
fn unreachable_reason(destination: &str, lida: &str, out: &Output) -> String {
    let said = String::from_utf8_lossy(&out.stderr).trim().to_owned();
    match out.status.code() {
        // ssh's own failure: connection, host key, login. BatchMode never asks about a host
        // key: the user accepts it once by hand.
        Some(255) if said.contains("Host key verification failed") => format!(
            "ssh to `{destination}` failed: {said} (the launcher never asks: run `ssh \
             {destination} true` once by hand to check and accept its host key)"
        ),
        Some(255) => format!("ssh to `{destination}` failed: {said}"),
        Some(126 | 127) => format!(
            "`{lida}` cannot be run there ({said}): install this build there and name it in \
             `lida = \"/path/to/lida\"` of the host's entry"
        ),
        _ => format!("`{lida} --version` failed there ({}): {said}", out.status),
    }
}

/// Copies `from`'s lines to this process's standard error, each prefixed `prefix: `, on a
/// thread of its own (until the stream ends).
fn stream(prefix: String, from: impl Read + Send + 'static) -> JoinHandle<()> {
    std::thread::spawn(move || {
        for line in BufReader::new(from).lines().map_while(Result::ok) {
            eprintln!("{prefix}: {line}");
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(lida: Option<&str>, workdir: Option<&str>) -> HostConfig {
        HostConfig {
            ssh: "u@h".into(),
            lida: lida.map(Into::into),
            workdir: workdir.map(Into::into),
            env: Default::default(),
        }
    }

    #[test]
    fn the_remote_line_quotes_every_word_for_the_remote_shell() {
        let line = SshHosts::remote_line(&entry(None, None), &["--version"]).unwrap();
        assert_eq!(line, "exec lida --version");
        let line = SshHosts::remote_line(
            &entry(Some("/opt/my lida"), Some("/tmp/a b")),
            &["node", "x;y"],
        )
        .unwrap();
        assert_eq!(line, "cd '/tmp/a b' && exec '/opt/my lida' node 'x;y'");
        assert_eq!(shlex::split(&line).unwrap()[1], "/tmp/a b");
    }

    #[test]
    fn loopback_routers_are_told_apart() {
        for endpoint in ["tcp/127.0.0.1:7447", "tcp/localhost:1", "tcp/[::1]:7447"] {
            assert!(is_loopback(endpoint), "{endpoint}");
        }
        for endpoint in [
            "tcp/10.0.0.1:7447",
            "tls/router.example:7448",
            "tcp/[fe80::1]:1",
        ] {
            assert!(!is_loopback(endpoint), "{endpoint}");
        }
    }

    #[test]
    fn control_sockets_live_in_a_folder_of_the_run() {
        let hosts = BTreeMap::from([("b".to_owned(), entry(None, None))]);
        let ssh = SshHosts::new("r1", hosts.iter(), String::new()).unwrap();
        let (command, _) = ssh.command("b").unwrap();
        let args: Vec<String> = command
            .get_args()
            .map(|a| a.to_string_lossy().into_owned())
            .collect();
        assert!(args.contains(&"BatchMode=yes".to_owned()), "{args:?}");
        let control = args.iter().find(|a| a.starts_with("ControlPath=")).unwrap();
        assert!(control.contains("lida-ssh-r1-"), "{control}");
        assert_eq!(args.last().unwrap(), "u@h");
        assert!(ssh.command("c").is_err());
    }
}
