//! Shared helpers of the servo integration tests: locating `../shared`, checking for the
//! SDK, and peer processes on a pty.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// `<workspace>/../shared/tools/dxl-peer`, or `None` (with a printed notice) when absent.
#[allow(dead_code)]
pub(crate) fn dxl_peer() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/tools/dxl-peer");
    if dir.join("sim_servo.py").is_file() {
        Some(dir)
    } else {
        println!(
            "SKIP: {} not found (the shared/ folder is absent)",
            dir.display()
        );
        None
    }
}

/// Whether `python3 -c "import dynamixel_sdk"` works; prints a notice when not.
#[allow(dead_code)]
pub(crate) fn have_sdk() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import dynamixel_sdk"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        println!("SKIP: python3 cannot import dynamixel_sdk (pip install dynamixel-sdk)");
    }
    ok
}

/// A unique temporary path for a pty symlink.
#[allow(dead_code)]
pub(crate) fn temp_link(tag: &str) -> PathBuf {
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    let n = N.fetch_add(1, Ordering::SeqCst);
    std::env::temp_dir().join(format!("hrc-{tag}-{}-{n}", std::process::id()))
}

/// A child process that is stopped (SIGTERM, then reaped) when dropped.
pub(crate) struct Peer {
    pub(crate) child: Child,
    pub(crate) link: PathBuf,
}

impl Peer {
    /// Start `cmd`, which must create the symlink `link` to its pty; wait until it exists.
    #[allow(dead_code)]
    pub(crate) fn start(mut cmd: Command, link: PathBuf) -> Peer {
        let child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn peer");
        let mut peer = Peer { child, link };
        let deadline = Instant::now() + Duration::from_secs(20);
        while !peer.link.exists() {
            if let Ok(Some(status)) = peer.child.try_wait() {
                panic!("peer exited early with {status}");
            }
            assert!(
                Instant::now() < deadline,
                "peer did not create {}",
                peer.link.display()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        peer
    }

    /// Stop the peer now (SIGTERM) and wait for it.
    pub(crate) fn stop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let pid = nix::unistd::Pid::from_raw(self.child.id() as i32);
            let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM);
            let deadline = Instant::now() + Duration::from_secs(5);
            while Instant::now() < deadline {
                if let Ok(Some(_)) = self.child.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        self.stop();
        let _ = std::fs::remove_file(&self.link);
    }
}
