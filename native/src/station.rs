//! The station run loop and what it plugs together: a clock, a frame source and a servo
//! port. `hrc-station run` plugs in the wall clock, the V4L2 camera and the U2D2 serial
//! port; `hrc-station sim` plugs in simulated time, the synthetic operator's frames and the
//! simulated servo bus. Everything else is the same code.
//!
//! This module also finds the U2D2 when no bus path is given (by its USB id in sysfs).

use std::path::{Path, PathBuf};
use std::time::Instant;

use hrc_core::time::Millis;

/// Where time comes from. The loop never reads a clock any other way, so the simulation
/// runs on simulated time as fast as the CPU allows.
pub trait Clock {
    /// The current time.
    fn now(&self) -> Millis;
    /// Wait (or, simulated, jump) until `t`; returns at once if `t` is past.
    fn sleep_until(&mut self, t: Millis);
}

/// Real time since the clock was made.
#[derive(Debug, Clone)]
pub struct WallClock {
    start: Instant,
}

impl WallClock {
    /// A clock reading 0 now.
    #[must_use]
    pub fn new() -> WallClock {
        WallClock {
            start: Instant::now(),
        }
    }
}

impl Default for WallClock {
    fn default() -> Self {
        WallClock::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> Millis {
        Millis(u64::try_from(self.start.elapsed().as_millis()).unwrap_or(u64::MAX))
    }

    fn sleep_until(&mut self, t: Millis) {
        let now = self.now();
        if t > now {
            std::thread::sleep(std::time::Duration::from_millis(t.since(now)));
        }
    }
}

/// Simulated time: `sleep_until` jumps forward, nothing waits.
#[derive(Debug, Clone, Default)]
pub struct SimClock {
    now: Millis,
}

impl SimClock {
    /// A clock at `start`.
    #[must_use]
    pub fn new(start: Millis) -> SimClock {
        SimClock { now: start }
    }
}

impl Clock for SimClock {
    fn now(&self) -> Millis {
        self.now
    }

    fn sleep_until(&mut self, t: Millis) {
        // Time never runs backwards.
        self.now = self.now.max(t);
    }
}

/// The U2D2's USB vendor:product (FTDI FT232H, robot.md §4).
pub const U2D2_USB_ID: (u16, u16) = (0x0403, 0x6014);

/// One USB serial device found in sysfs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SerialDevice {
    /// `/dev/ttyUSBn`.
    pub dev: PathBuf,
    /// USB vendor and product id.
    pub usb_id: (u16, u16),
    /// The FTDI latency timer in ms, if the driver exposes it.
    pub latency_timer_ms: Option<u32>,
}

fn read_hex(path: &Path) -> Option<u16> {
    let text = std::fs::read_to_string(path).ok()?;
    u16::from_str_radix(text.trim(), 16).ok()
}

/// Every `ttyUSB*`/`ttyACM*` device under `sysfs` (normally `/sys`) with its USB id, sorted
/// by name. Devices whose USB ancestry cannot be read are left out.
#[must_use]
pub fn list_usb_serial(sysfs: &Path) -> Vec<SerialDevice> {
    let Ok(entries) = std::fs::read_dir(sysfs.join("class/tty")) else {
        return Vec::new();
    };
    let mut found: Vec<SerialDevice> = entries
        .filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            if !(name.starts_with("ttyUSB") || name.starts_with("ttyACM")) {
                return None;
            }
            // class/tty/ttyUSB0/device -> .../<usb device>/<interface>/ttyUSB0; the USB
            // device directory is the nearest ancestor with an idVendor file.
            let dev_dir = std::fs::canonicalize(e.path().join("device")).ok()?;
            let usb = dev_dir
                .ancestors()
                .find(|d| d.join("idVendor").is_file())?
                .to_path_buf();
            let usb_id = (
                read_hex(&usb.join("idVendor"))?,
                read_hex(&usb.join("idProduct"))?,
            );
            let latency_timer_ms = std::fs::read_to_string(dev_dir.join("latency_timer"))
                .ok()
                .and_then(|t| t.trim().parse().ok());
            Some(SerialDevice {
                dev: PathBuf::from("/dev").join(&name),
                usb_id,
                latency_timer_ms,
            })
        })
        .collect();
    found.sort_by(|a, b| a.dev.cmp(&b.dev));
    found
}

/// Why the U2D2 could not be picked automatically.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FindBusError {
    /// No device with the U2D2's USB id.
    #[error("no U2D2 (USB 0403:6014) found; plug it in, or give the port with --bus /dev/ttyUSBn (serial devices seen: {})", seen_list(seen))]
    NotFound {
        /// The USB serial devices that are there.
        seen: Vec<SerialDevice>,
    },
    /// More than one: the user must choose.
    #[error("{} U2D2s found ({}); choose one with --bus", found.len(), seen_list(found))]
    Ambiguous {
        /// The candidates.
        found: Vec<SerialDevice>,
    },
}

fn seen_list(devs: &[SerialDevice]) -> String {
    if devs.is_empty() {
        return "none".to_owned();
    }
    let parts: Vec<String> = devs
        .iter()
        .map(|d| format!("{} {:04x}:{:04x}", d.dev.display(), d.usb_id.0, d.usb_id.1))
        .collect();
    parts.join(", ")
}

/// Finds the one U2D2 under `sysfs`.
///
/// # Errors
/// None or several found.
pub fn find_u2d2(sysfs: &Path) -> Result<SerialDevice, FindBusError> {
    let all = list_usb_serial(sysfs);
    let mut u2d2: Vec<SerialDevice> = all
        .iter()
        .filter(|d| d.usb_id == U2D2_USB_ID)
        .cloned()
        .collect();
    match u2d2.len() {
        0 => Err(FindBusError::NotFound { seen: all }),
        1 => Ok(u2d2.remove(0)),
        _ => Err(FindBusError::Ambiguous { found: u2d2 }),
    }
}

/// A warning when the FTDI latency timer will make every servo round trip slow.
#[must_use]
pub fn latency_warning(dev: &SerialDevice) -> Option<String> {
    let ms = dev.latency_timer_ms?;
    let name = dev.dev.file_name()?.to_string_lossy();
    (ms > 1).then(|| {
        format!(
            "{}: FTDI latency timer is {ms} ms, so each servo round trip takes ≈{ms} ms; set it to 1 with `echo 1 | sudo tee /sys/bus/usb-serial/devices/{name}/latency_timer`",
            dev.dev.display()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_clock_jumps_and_never_goes_back() {
        let mut c = SimClock::new(Millis(100));
        c.sleep_until(Millis(250));
        assert_eq!(c.now(), Millis(250));
        c.sleep_until(Millis(200));
        assert_eq!(c.now(), Millis(250));
    }

    /// Builds a fake sysfs: `class/tty/<name>/device` linking into a USB device tree.
    fn fake_sysfs(tag: &str, devs: &[(&str, &str, &str, Option<&str>)]) -> PathBuf {
        let root = std::env::temp_dir().join(format!("hrc-sysfs-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        for (i, (name, vid, pid, latency)) in devs.iter().enumerate() {
            let usb = root.join(format!("devices/pci0/usb1/1-{i}"));
            let tty = usb.join(format!("1-{i}:1.0/{name}"));
            std::fs::create_dir_all(&tty).unwrap();
            std::fs::write(usb.join("idVendor"), format!("{vid}\n")).unwrap();
            std::fs::write(usb.join("idProduct"), format!("{pid}\n")).unwrap();
            if let Some(l) = latency {
                std::fs::write(tty.join("latency_timer"), format!("{l}\n")).unwrap();
            }
            let class = root.join("class/tty").join(name);
            std::fs::create_dir_all(&class).unwrap();
            std::os::unix::fs::symlink(&tty, class.join("device")).unwrap();
        }
        std::fs::create_dir_all(root.join("class/tty/tty0")).unwrap();
        root
    }

    #[test]
    fn finds_the_u2d2_among_serial_devices() {
        let root = fake_sysfs(
            "one",
            &[
                ("ttyUSB0", "10c4", "ea60", None),
                ("ttyUSB1", "0403", "6014", Some("16")),
            ],
        );
        let d = find_u2d2(&root).unwrap();
        assert_eq!(d.dev, PathBuf::from("/dev/ttyUSB1"));
        assert_eq!(d.latency_timer_ms, Some(16));
        let w = latency_warning(&d).unwrap();
        assert!(
            w.contains("/sys/bus/usb-serial/devices/ttyUSB1/latency_timer"),
            "{w}"
        );
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn none_or_two_u2d2s_are_errors_that_list_what_is_there() {
        let root = fake_sysfs("none", &[("ttyACM0", "2341", "0043", None)]);
        let err = find_u2d2(&root).unwrap_err();
        assert!(err.to_string().contains("/dev/ttyACM0 2341:0043"), "{err}");
        std::fs::remove_dir_all(&root).unwrap();

        let root = fake_sysfs(
            "two",
            &[
                ("ttyUSB0", "0403", "6014", Some("1")),
                ("ttyUSB1", "0403", "6014", Some("1")),
            ],
        );
        assert!(matches!(
            find_u2d2(&root),
            Err(FindBusError::Ambiguous { found }) if found.len() == 2
        ));
        std::fs::remove_dir_all(&root).unwrap();

        assert!(matches!(
            find_u2d2(Path::new("/nonexistent")),
            Err(FindBusError::NotFound { seen }) if seen.is_empty()
        ));
    }

    #[test]
    fn a_one_ms_latency_timer_needs_no_warning() {
        let d = SerialDevice {
            dev: PathBuf::from("/dev/ttyUSB0"),
            usb_id: U2D2_USB_ID,
            latency_timer_ms: Some(1),
        };
        assert_eq!(latency_warning(&d), None);
    }
}
