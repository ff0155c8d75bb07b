//! `hrc-station bus`: its arguments and its call (`bus scan`).

use crate::bus::driver::{Driver, DriverError};
use crate::bus::serial::{Port, SerialPort, DEFAULT_BAUD};
use anyhow::{bail, Context};
use hrc_core::servo::control_table::xm430;
use hrc_core::servo::units;
use std::path::PathBuf;
use std::time::Duration;

/// `hrc-station bus`.
#[derive(Debug, clap::Args)]
pub struct BusArgs {
    #[command(subcommand)]
    command: BusCommand,
}

#[derive(Debug, clap::Subcommand)]
enum BusCommand {
    /// Ping servo IDs and print model, firmware, position, voltage, temperature and
    /// hardware error status of each servo that answers.
    Scan(ScanArgs),
}

#[derive(Debug, clap::Args)]
struct ScanArgs {
    /// Serial device (default: the first U2D2, USB 0403:6014).
    #[arg(long, value_name = "PATH")]
    bus: Option<PathBuf>,
    /// Line speed in bps.
    #[arg(long, default_value_t = DEFAULT_BAUD)]
    baud: u32,
    /// IDs to ping: a range `A-B` / `A..=B`, or a list `11,12,13`.
    #[arg(long, default_value = "0-252", value_parser = parse_ids)]
    ids: IdList,
    /// Reply margin per ping in ms (default: 2 × the adapter's latency timer + 2 ms).
    #[arg(long, value_name = "MS")]
    timeout_ms: Option<u64>,
}

#[derive(Debug, Clone)]
struct IdList(Vec<u8>);

fn parse_ids(text: &str) -> Result<IdList, String> {
    let id = |s: &str| -> Result<u8, String> {
        let v: u8 = s.trim().parse().map_err(|_| format!("bad ID {s:?}"))?;
        if v > 252 {
            return Err(format!("ID {v} is outside 0..=252"));
        }
        Ok(v)
    };
    let range = text.split_once("..=").or_else(|| text.split_once('-'));
    let ids: Vec<u8> = match range {
        Some((a, b)) => {
            let (a, b) = (id(a)?, id(b)?);
            if a > b {
                return Err(format!("empty range {a}..={b}"));
            }
            (a..=b).collect()
        }
        None => text.split(',').map(id).collect::<Result<_, _>>()?,
    };
    Ok(IdList(ids))
}

/// Run a `bus` subcommand.
pub fn run(args: BusArgs) -> anyhow::Result<()> {
    match args.command {
        BusCommand::Scan(a) => scan(a),
    }
}

fn scan(args: ScanArgs) -> anyhow::Result<()> {
    let port = SerialPort::open(args.bus.as_deref(), args.baud).context(
        "cannot reach the servo bus (is the U2D2 plugged in, and is the path right? \
         `ls -l /dev/serial/by-id/` lists USB serial devices)",
    )?;
    if let Some(w) = port.latency_warning() {
        eprintln!("{w}");
    }
    let name = port.name();
    let mut driver = Driver::new(port);
    if let Some(ms) = args.timeout_ms {
        let mut c = driver.config();
        c.margin = Duration::from_millis(ms);
        driver.set_config(c);
    }
    let ids = &args.ids.0;
    eprintln!(
        "scanning {} IDs ({}..={}) on {name} at {} bps",
        ids.len(),
        ids.first().unwrap_or(&0),
        ids.last().unwrap_or(&0),
        args.baud
    );
    println!(
        "{:>3}  {:<18} {:>3}  {:>20}  {:>7}  {:>5}  hardware error",
        "ID", "model", "fw", "present position", "voltage", "temp"
    );
    let mut found = 0;
    for &id in ids {
        let status = match driver.ping_status(id) {
            Ok(s) => s,
            Err(DriverError::Timeout { .. }) => continue,
            Err(e @ DriverError::Disconnected(_)) => {
                return Err(e).context(format!("while pinging ID {id}"))
            }
            Err(e) => {
                println!("{id:>3}  answered, but: {e}");
                found += 1;
                continue;
            }
        };
        found += 1;
        let (model, fw) = match *status.params {
            [m0, m1, fw] => (u16::from_le_bytes([m0, m1]), fw),
            _ => {
                println!(
                    "{id:>3}  malformed ping reply ({} bytes)",
                    status.params.len()
                );
                continue;
            }
        };
        // Present Position(132) … Present Temperature(146) in one read; the alert bit does
        // not invalidate the data, so the raw status is used.
        let present = driver.read_status(id, 132, 15).and_then(|r| {
            if let Some(error) = r.error.number() {
                return Err(DriverError::Status {
                    id,
                    error,
                    alert: r.error.alert(),
                });
            }
            Ok(r.params)
        });
        let (pos, volt, temp) = match present.as_deref() {
            Ok([p0, p1, p2, p3, _, _, _, _, _, _, _, _, v0, v1, t]) => {
                let p = i32::from_le_bytes([*p0, *p1, *p2, *p3]);
                (
                    format!("{p} ({:+.3} rad)", units::ticks_to_rad(p)),
                    format!(
                        "{:.1} V",
                        units::voltage_to_volts(i32::from(u16::from_le_bytes([*v0, *v1])))
                    ),
                    format!("{t} °C"),
                )
            }
            Ok(other) => (format!("? ({} bytes)", other.len()), "?".into(), "?".into()),
            Err(e) => (format!("? ({e})"), "?".into(), "?".into()),
        };
        let hw = match driver.hardware_error(id) {
            Ok(h) => h.to_string(),
            Err(e) => format!("? ({e})"),
        };
        let alert = if status.error.alert() { " [alert]" } else { "" };
        println!(
            "{id:>3}  {:<18} {fw:>3}  {pos:>20}  {volt:>7}  {temp:>5}  {hw}{alert}",
            format!("{model} {}", model_name(model))
        );
    }
    if found == 0 {
        bail!(
            "no servo answered on {name} at {} bps (IDs {}..={}). Check that the servos are powered \
             (the U2D2 does not power them: use the 12 V supply), the baud rate (factory default is \
             57600: try --baud 57600; ROBOTIS software sets 1000000) and the cable.",
            args.baud,
            ids.first().unwrap_or(&0),
            ids.last().unwrap_or(&0)
        );
    }
    eprintln!("{found} servo(s) found");
    Ok(())
}

fn model_name(model: u16) -> &'static str {
    if model == xm430::MODEL {
        "XM430-W350"
    } else {
        "unknown model"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn id_syntax() {
        assert_eq!(parse_ids("0-252").map(|l| l.0.len()), Ok(253));
        assert_eq!(
            parse_ids("11..=15").map(|l| l.0),
            Ok(vec![11, 12, 13, 14, 15])
        );
        assert_eq!(parse_ids("11,13").map(|l| l.0), Ok(vec![11, 13]));
        assert!(parse_ids("5-3").is_err());
        assert!(parse_ids("253").is_err());
        assert!(parse_ids("x").is_err());
    }
}
