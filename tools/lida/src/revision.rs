//! Which code is running: the git revision built into the binary (`build.rs`).

/// The git revision lida was built from (the working directory's checkout's if the build
/// knew none).
pub fn git_revision() -> String {
    let built = env!("LIDA_GIT_REVISION");
    if !built.is_empty() && built != "unknown" {
        return built.to_owned();
    }
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
        .unwrap_or_default()
}
