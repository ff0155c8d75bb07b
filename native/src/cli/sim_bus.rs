//! `hrc-station sim-bus --pty`: five simulated servos on a pseudo-terminal, for outside
//! tools such as the ROBOTIS SDK; its arguments and its loop.

use anyhow::{bail, Context};
use hrc_core::servo::sim::{Injection, ServoConfig, SimBus, SimConfig};
use hrc_core::servo::HardwareError;
use hrc_core::time::Millis;
use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// `hrc-station sim-bus`: simulated XM430-W350 servos on a pseudo-terminal.
#[derive(Debug, clap::Args)]
pub struct SimBusArgs {
    /// Serve the bus on a pseudo-terminal and print its path (required: the only transport).
    #[arg(long)]
    pty: bool,
    /// Also create a symlink to the pty at this path (removed on exit).
    #[arg(long, value_name = "PATH")]
    link: Option<PathBuf>,
    /// Servo IDs, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "11,12,13,14,15")]
    ids: Vec<u8>,
    /// Set Hardware Error Status bits on a servo, optionally after some seconds
    /// (e.g. 13:0x20 or 13:0x20@2.5). Repeatable.
    #[arg(long, value_name = "ID:BITS[@SECONDS]", value_parser = parse_inject)]
    inject: Vec<Injection>,
    /// Firmware version reported by Ping.
    #[arg(long, default_value_t = 48)]
    firmware: u8,
    /// Initial Present Position of every servo, pulses.
    #[arg(long, default_value_t = 2048)]
    start_pos: i32,
    /// Silent time after Reboot, ms.
    #[arg(long, default_value_t = 100)]
    reboot_ms: u64,
    /// Start the last ID in current-based position mode (5), like the OpenMANIPULATOR-X gripper.
    #[arg(long)]
    gripper_preset: bool,
    /// Log every packet (hex) to stderr.
    #[arg(long)]
    verbose: bool,
}

/// `ID:BITS[@SECONDS]`, numbers in decimal or 0x hex.
fn parse_inject(text: &str) -> Result<Injection, String> {
    let (spec, at) = match text.split_once('@') {
        Some((s, secs)) => {
            let secs: f64 = secs
                .parse()
                .map_err(|_| format!("bad delay {secs:?} in {text:?}"))?;
            if !(0.0..=1e6).contains(&secs) {
                return Err(format!("delay {secs} s out of range"));
            }
            (s, Millis((secs * 1000.0).round() as u64))
        }
        None => (text, Millis(0)),
    };
    let (id, bits) = spec
        .split_once(':')
        .ok_or_else(|| format!("expected ID:BITS, got {text:?}"))?;
    let id = parse_u8(id).ok_or_else(|| format!("bad ID {id:?}"))?;
    let bits = parse_u8(bits).ok_or_else(|| format!("bad bits {bits:?}"))?;
    Ok(Injection {
        id,
        bits: HardwareError(bits),
        at,
    })
}

fn parse_u8(s: &str) -> Option<u8> {
    let s = s.trim();
    match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        Some(hex) => u8::from_str_radix(hex, 16).ok(),
        None => s.parse().ok(),
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|b| format!("{b:02X}"))
        .collect::<Vec<_>>()
        .join(" ")
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: nix::libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Run the pty simulator until SIGINT/SIGTERM.
pub fn run(args: SimBusArgs) -> anyhow::Result<()> {
    if !args.pty {
        bail!("sim-bus needs --pty (a pseudo-terminal is the only transport it serves)");
    }
    if let Some(bad) = args.ids.iter().find(|&&id| id > 252) {
        bail!("servo ID {bad} is outside 0..=252");
    }
    let mut config = SimConfig::with_ids(&args.ids);
    config.reboot_ms = args.reboot_ms;
    config.injections = args.inject.clone();
    for s in &mut config.servos {
        *s = ServoConfig {
            firmware: args.firmware,
            start_position: args.start_pos,
            ..*s
        };
    }
    let mut bus = SimBus::new(config);
    let epoch = Instant::now();

    let pty = nix::pty::openpty(None, None).context("openpty")?;
    // SAFETY: openpty just returned these two descriptors; nothing else owns them, so
    // OwnedFd may close them when dropped.
    let (master, slave) = unsafe {
        (
            OwnedFd::from_raw_fd(pty.master),
            OwnedFd::from_raw_fd(pty.slave),
        )
    };
    // Raw mode before any client opens it: no echo, no CR/LF translation of the bytes.
    let mut t = nix::sys::termios::tcgetattr(slave.as_raw_fd()).context("tcgetattr")?;
    nix::sys::termios::cfmakeraw(&mut t);
    nix::sys::termios::tcsetattr(slave.as_raw_fd(), nix::sys::termios::SetArg::TCSANOW, &t)
        .context("tcsetattr")?;
    let path = nix::unistd::ttyname(slave.as_raw_fd()).context("ttyname")?;
    if let Some(link) = &args.link {
        if link.symlink_metadata().is_ok() {
            std::fs::remove_file(link)
                .with_context(|| format!("removing old {}", link.display()))?;
        }
        std::os::unix::fs::symlink(&path, link)
            .with_context(|| format!("symlink {}", link.display()))?;
    }
    let handler = nix::sys::signal::SigAction::new(
        nix::sys::signal::SigHandler::Handler(on_signal),
        nix::sys::signal::SaFlags::empty(),
        nix::sys::signal::SigSet::empty(),
    );
    for sig in [
        nix::sys::signal::Signal::SIGINT,
        nix::sys::signal::Signal::SIGTERM,
    ] {
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        unsafe { nix::sys::signal::sigaction(sig, &handler) }.context("sigaction")?;
    }
    println!("{}", path.display());
    std::io::stdout().flush().ok();
    eprintln!(
        "sim-bus: XM430-W350 IDs {:?} on {}{}; Ctrl-C to stop",
        args.ids,
        path.display(),
        args.link
            .as_ref()
            .map(|l| format!(" (link {})", l.display()))
            .unwrap_or_default()
    );

    // The slave fd stays open here so the master never reads EIO while no client is
    // connected, and a client can close and reopen the port.
    let _slave = slave;
    let mut master = File::from(master);
    let mut buf = [0u8; 4096];
    let mut tx = Vec::new();
    let result = loop {
        if STOP.load(Ordering::SeqCst) {
            break Ok(());
        }
        let now = Millis(u64::try_from(epoch.elapsed().as_millis()).unwrap_or(u64::MAX));
        let mut fds = [nix::poll::PollFd::new(
            master.as_raw_fd(),
            nix::poll::PollFlags::POLLIN,
        )];
        let ready = match nix::poll::poll(&mut fds, 2) {
            Ok(n) => n > 0,
            Err(nix::errno::Errno::EINTR) => continue,
            Err(e) => break Err(anyhow::Error::from(e).context("poll")),
        };
        if !ready {
            bus.advance(now);
            continue;
        }
        let n = match master.read(&mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(_) => {
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
        };
        let rx = &buf[..n];
        if args.verbose {
            eprintln!(
                "sim-bus: {:>9.3} ms rx {}",
                epoch.elapsed().as_secs_f64() * 1e3,
                hex(rx)
            );
        }
        bus.handle(now, rx, &mut tx);
        if !tx.is_empty() {
            if args.verbose {
                eprintln!(
                    "sim-bus: {:>9.3} ms tx {}",
                    epoch.elapsed().as_secs_f64() * 1e3,
                    hex(&tx)
                );
            }
            if let Err(e) = master.write_all(&tx) {
                break Err(anyhow::Error::from(e).context("writing to the pty"));
            }
            tx.clear();
        }
    };
    if let Some(link) = &args.link {
        let _ = std::fs::remove_file(link);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inject_syntax() {
        assert_eq!(
            parse_inject("13:0x20"),
            Ok(Injection {
                id: 13,
                bits: HardwareError(0x20),
                at: Millis(0)
            })
        );
        assert_eq!(
            parse_inject("12:4@2.5"),
            Ok(Injection {
                id: 12,
                bits: HardwareError(4),
                at: Millis(2500)
            })
        );
        assert!(parse_inject("13").is_err());
        assert!(parse_inject("300:1").is_err());
        assert!(parse_inject("1:1@-3").is_err());
    }
}
