//! The logins of a secure router (`examples/zenoh/router.json5`), for the tests that run one.

use super::root;
use std::path::{Path, PathBuf};

/// The logins of a secure router: its dictionary and the two users' client configs, made from
/// the shipped `examples/zenoh/*-client.json5` with fresh passwords, readable by their owner
/// only.
pub struct Logins {
    /// The router's dictionary.
    pub users: PathBuf,
    /// User `lida`'s client config.
    pub lida: PathBuf,
    /// User `viewer`'s client config.
    pub viewer: PathBuf,
    /// User `lida` with a wrong password.
    pub wrong: PathBuf,
    /// User `lida`'s password (no process's command line may hold it).
    pub lida_password: String,
}

impl Logins {
    /// Writes them in `dir`, with fresh passwords.
    pub fn write(dir: &Path) -> Self {
        use std::os::unix::fs::PermissionsExt;
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos();
        let password = |user: &str| format!("{user}-{nanos:x}-{}", std::process::id());
        let private = |name: &str, text: String| {
            let path = dir.join(name);
            std::fs::write(&path, text).unwrap();
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
            path
        };
        let client = |template: &str, user: &str, pass: &str| {
            let text =
                std::fs::read_to_string(root().join("examples/zenoh").join(template)).unwrap();
            let placeholder = format!("CHANGE-ME-{user}");
            assert!(text.contains(&placeholder), "{template} has a placeholder");
            text.replace(&placeholder, pass)
        };
        let (lida, viewer) = (password("lida"), password("viewer"));
        Self {
            users: private("users.txt", format!("lida:{lida}\nviewer:{viewer}\n")),
            lida: private("lida.json5", client("lida-client.json5", "lida", &lida)),
            viewer: private(
                "viewer.json5",
                client("viewer-client.json5", "viewer", &viewer),
            ),
            wrong: private("wrong.json5", client("lida-client.json5", "lida", "not-it")),
            lida_password: lida.clone(),
        }
    }
}
