//! The byte transport under the servo driver: the [`Port`] trait (write all, read with a
//! deadline) and its implementation over a real serial device (the U2D2) via `serialport`.
//! The in-process implementation over the simulated bus is in `simbus.rs`.

use std::io;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// USB vendor:product of the U2D2 (FTDI FT232H).
pub const U2D2_VID: u16 = 0x0403;
/// USB product ID of the U2D2.
pub const U2D2_PID: u16 = 0x6014;
/// Bus speed ROBOTIS software uses for the OpenMANIPULATOR-X.
pub const DEFAULT_BAUD: u32 = 1_000_000;
/// The FTDI driver's default latency timer, also what dynamixel-sdk assumes.
pub const DEFAULT_LATENCY: Duration = Duration::from_millis(16);

/// Why the transport failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PortError {
    /// The device could not be opened.
    #[error("cannot open serial port {path}: {reason}")]
    Open {
        path: PathBuf,
        reason: serialport::Error,
    },
    /// No path was given and no U2D2 (USB 0403:6014) is plugged in.
    #[error("no U2D2 found (USB {U2D2_VID:04x}:{U2D2_PID:04x}); serial ports seen: {seen}; pass --bus PATH")]
    NoU2d2 { seen: String },
    /// The device went away (unplugged, simulator closed).
    #[error("serial port {path} disconnected: {reason}")]
    Disconnected { path: String, reason: io::Error },
    /// Any other I/O failure.
    #[error("serial port {path}: {reason}")]
    Io { path: String, reason: io::Error },
}

/// A byte pipe to the servo bus.
pub trait Port {
    /// Send every byte.
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), PortError>;
    /// Read what has arrived into `buf`, waiting at most until `deadline`. `Ok(0)` means the
    /// deadline passed with nothing received.
    fn read(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize, PortError>;
    /// Drop received bytes nobody has read yet (stale replies).
    fn discard_input(&mut self) -> Result<(), PortError>;
    /// Line speed, for wire-time estimates.
    fn baud(&self) -> u32;
    /// Time to add to the wire time before a reply counts as missing: USB adapters hold
    /// short packets for up to their latency timer, in each direction.
    fn latency_margin(&self) -> Duration;
    /// A human name (path) for messages.
    fn name(&self) -> String;
}

/// Classify an I/O error: hang-up, EIO, ENXIO and ENODEV mean the device is gone.
pub fn io_error(path: &str, reason: io::Error) -> PortError {
    let gone = matches!(reason.kind(), io::ErrorKind::BrokenPipe | io::ErrorKind::UnexpectedEof)
        || matches!(reason.raw_os_error(), Some(5 | 6 | 19))
        // serialport reports errno as text only ("I/O error" = EIO, from nix's descriptions).
        || ["I/O error", "Input/output error", "No such device", "Broken pipe"]
            .iter()
            .any(|t| reason.to_string().contains(t));
    if gone {
        PortError::Disconnected {
            path: path.to_owned(),
            reason,
        }
    } else {
        PortError::Io {
            path: path.to_owned(),
            reason,
        }
    }
}

/// A real serial device.
pub struct SerialPort {
    port: serialport::TTYPort,
    path: String,
    baud: u32,
    latency: Option<Duration>,
}

impl SerialPort {
    /// Open `path`, or the first U2D2 when `path` is `None`, at `baud` 8N1.
    pub fn open(path: Option<&Path>, baud: u32) -> Result<SerialPort, PortError> {
        let path = match path {
            Some(p) => p.to_path_buf(),
            None => find_u2d2()?,
        };
        let port = serialport::new(path.to_string_lossy(), baud)
            .timeout(Duration::from_millis(10))
            .open_native()
            .map_err(|reason| PortError::Open {
                path: path.clone(),
                reason,
            })?;
        let latency = latency_timer(&path);
        Ok(SerialPort {
            port,
            path: path.display().to_string(),
            baud,
            latency,
        })
    }

    /// The FTDI latency timer read from sysfs, if the device has one.
    pub fn latency_timer(&self) -> Option<Duration> {
        self.latency
    }

    /// A warning with the fix when the latency timer is above 1 ms.
    pub fn latency_warning(&self) -> Option<String> {
        let tty = tty_name(Path::new(&self.path)).unwrap_or_else(|| "ttyUSB0".into());
        latency_warning(&self.path, &tty, self.latency?)
    }
}

/// The warning for a USB serial adapter whose latency timer holds replies back.
fn latency_warning(path: &str, tty: &str, latency: Duration) -> Option<String> {
    if latency <= Duration::from_millis(1) {
        return None;
    }
    Some(format!(
        "warning: {path} has a USB latency timer of {} ms, so every servo round trip takes about \
         that long. Fix now: echo 1 | sudo tee /sys/bus/usb-serial/devices/{tty}/latency_timer\n\
         Fix for good, as a udev rule (e.g. /etc/udev/rules.d/99-u2d2.rules):\n  \
         KERNEL==\"ttyUSB*\", DRIVERS==\"ftdi_sio\", MODE=\"0666\", ATTR{{device/latency_timer}}=\"1\"",
        latency.as_millis()
    ))
}

fn tty_name(path: &Path) -> Option<String> {
    let real = std::fs::canonicalize(path).ok()?;
    Some(real.file_name()?.to_string_lossy().into_owned())
}

/// `/sys/bus/usb-serial/devices/<tty>/latency_timer` in ms, for USB serial adapters.
fn latency_timer(path: &Path) -> Option<Duration> {
    let tty = tty_name(path)?;
    let text =
        std::fs::read_to_string(format!("/sys/bus/usb-serial/devices/{tty}/latency_timer")).ok()?;
    text.trim().parse::<u64>().ok().map(Duration::from_millis)
}

/// The device path of the first serial port with the U2D2's USB IDs.
fn find_u2d2() -> Result<PathBuf, PortError> {
    let ports = serialport::available_ports().unwrap_or_default();
    for p in &ports {
        if let serialport::SerialPortType::UsbPort(usb) = &p.port_type {
            if usb.vid == U2D2_VID && usb.pid == U2D2_PID {
                return Ok(PathBuf::from(&p.port_name));
            }
        }
    }
    let seen = if ports.is_empty() {
        "none".to_owned()
    } else {
        ports
            .iter()
            .map(|p| p.port_name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    Err(PortError::NoU2d2 { seen })
}

impl Port for SerialPort {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), PortError> {
        self.port
            .write_all(bytes)
            .and_then(|()| self.port.flush())
            .map_err(|e| io_error(&self.path, e))
    }

    fn read(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize, PortError> {
        let remaining = deadline.saturating_duration_since(Instant::now());
        if remaining.is_zero() {
            return Ok(0);
        }
        serialport::SerialPort::set_timeout(&mut self.port, remaining)
            .map_err(|e| io_error(&self.path, e.into()))?;
        match self.port.read(buf) {
            // A tty read of 0 bytes after poll said "readable" is end of file: the other side hung up.
            Ok(0) => Err(PortError::Disconnected {
                path: self.path.clone(),
                reason: io::Error::new(io::ErrorKind::UnexpectedEof, "end of file"),
            }),
            Ok(n) => Ok(n),
            Err(e) if e.kind() == io::ErrorKind::TimedOut => Ok(0),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => Ok(0),
            Err(e) => Err(io_error(&self.path, e)),
        }
    }

    fn discard_input(&mut self) -> Result<(), PortError> {
        serialport::SerialPort::clear(&self.port, serialport::ClearBuffer::Input)
            .map_err(|e| io_error(&self.path, e.into()))
    }

    fn baud(&self) -> u32 {
        self.baud
    }

    fn latency_margin(&self) -> Duration {
        // dynamixel-sdk's formula: the adapter may hold the request and the reply for one
        // latency period each, plus 2 ms of scheduling. A pty has no timer; keep the
        // default so a slow simulator process is not declared missing.
        2 * self.latency.unwrap_or(DEFAULT_LATENCY) + Duration::from_millis(2)
    }

    fn name(&self) -> String {
        self.path.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_warning_names_the_fix() {
        let w = latency_warning("/dev/ttyUSB0", "ttyUSB0", DEFAULT_LATENCY).unwrap_or_default();
        assert!(w.contains("16 ms"), "{w}");
        assert!(
            w.contains("echo 1 | sudo tee /sys/bus/usb-serial/devices/ttyUSB0/latency_timer"),
            "{w}"
        );
        assert!(w.contains("ATTR{device/latency_timer}=\"1\""), "{w}");
        assert_eq!(
            latency_warning("/dev/ttyUSB0", "ttyUSB0", Duration::from_millis(1)),
            None
        );
    }

    #[test]
    fn io_errors_are_classified() {
        assert!(matches!(
            io_error("p", io::Error::from_raw_os_error(5)),
            PortError::Disconnected { .. }
        ));
        assert!(matches!(
            io_error("p", io::Error::other("I/O error")),
            PortError::Disconnected { .. }
        ));
        assert!(matches!(
            io_error("p", io::Error::from_raw_os_error(13)),
            PortError::Io { .. }
        ));
    }
}
