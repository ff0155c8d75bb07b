//! Shared helpers of the command-line tests: the station binary, scratch directories and
//! failed runs. Each test binary uses some of them (hence the `dead_code` allowances).

use std::path::PathBuf;
use std::process::{Command, Output};

/// The `hrc-station` binary of this build.
#[allow(dead_code)]
pub(crate) fn station() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hrc-station"))
}

/// An empty directory `hrc-<suite>-<pid>-<name>` under the temp dir (emptied if it was there).
#[allow(dead_code)]
pub(crate) fn scratch(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hrc-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The stderr of a run that must have failed, and failed with a message, not a panic.
#[allow(dead_code)]
pub(crate) fn failed(out: Output) -> String {
    assert!(
        !out.status.success(),
        "succeeded: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!err.contains("panicked"), "{err}");
    err
}
