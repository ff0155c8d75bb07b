//! Start-up: the station's parts made from its config (recogniser, servo bus and arm,
//! camera), and `hrc-station run` put together from them.

use crate::bus::driver::Driver;
use crate::bus::serial::{Port, SerialPort};
use crate::camera::Camera;
use crate::config::{BusPath, StationConfig};
use crate::error::{BackgroundError, CalibrationError};
use crate::log::InspectionLog;
use crate::setup::palm_file::{describe, load_calibration};
use crate::setup::reference::Reference;
use crate::setup::reference_file::load_reference;
use crate::station::{
    run_loop, CameraSource, DriverArm, LoopSetup, PlannerDriver, StationError, Summary, WallClock,
};
use hrc_core::arm::ArmIds;
use hrc_core::planner::Planner;
use hrc_core::recognizer::{LandmarkNet, Recognizer};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Everything `hrc-station run` takes.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The configuration.
    pub config: StationConfig,
    /// Camera device (overrides the config).
    pub camera: Option<PathBuf>,
    /// Servo bus (overrides the config; `None` and config `auto` find the U2D2).
    pub bus: Option<PathBuf>,
    /// The inspection log.
    pub log: PathBuf,
    /// Stop after this many cycles.
    pub cycles: Option<u32>,
    /// Print every event.
    pub verbose: bool,
    /// The recogniser's learned second stage (`None`: classical only).
    pub landmark_net: Option<LandmarkNet>,
    /// Skin calibration file (overrides `[skin] calibration` of the config).
    pub skin_calibration: Option<PathBuf>,
    /// Reference frame of the empty scene (overrides `[camera] background` of the config).
    pub background: Option<PathBuf>,
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Runs the real station: the files named (skin calibration, reference of the empty scene)
/// are read first, then the servo bus is opened and every servo pinged, then the camera
/// (whose frame size the reference must have), then the log; each start-up failure says
/// what to check, and nothing moves before all of them passed.
///
/// # Errors
/// Start-up failures, or a camera that fails mid-run (after the arm was stopped).
pub fn run_station(opts: &RunOptions, out: &mut dyn Write) -> Result<Summary, StationError> {
    let cfg = &opts.config;
    // The recogniser first: a missing calibration file is a configuration error, reported
    // before any hardware is touched.
    let mut recognizer = make_recognizer(cfg, opts.landmark_net.clone(), out)?;
    use_skin_calibration(&mut recognizer, opts.skin_calibration.as_deref(), cfg, out)?;
    let reference = reference_for(cfg, opts.background.as_deref())?;
    let planner_cfg = cfg.planner_config();
    let arm = open_arm(cfg, opts.bus.as_deref(), out)?;
    let camera = open_camera(cfg, opts.camera.as_deref(), out)?;
    let size = camera.negotiated();
    use_background(
        &mut recognizer,
        reference.as_ref(),
        (size.width, size.height),
        out,
    )?;
    let planner = Planner::new(planner_cfg, cfg.layout.clone())?;
    let (log, earlier) = open_log(&opts.log, out)?;
    let _ = writeln!(
        out,
        "{earlier} earlier records in {}; Ctrl-C stops the station",
        opts.log.display()
    );
    let stop = stop_on_ctrl_c(out);
    let driver = PlannerDriver::new(planner, arm, cfg.timings.servo_poll_ms);
    let setup = LoopSetup {
        recognizer,
        log,
        cycles: opts.cycles,
        out,
        wall_time: true,
        stop: Some(stop),
        estop: None,
        verbose: opts.verbose,
    };
    run_loop(
        setup,
        CameraSource::new(camera),
        driver,
        WallClock::new(),
        |_| {},
    )
}

/// Opens the servo bus `bus` (default: the config's `bus.path`; `auto` finds the U2D2) at
/// the config's baud rate and connects the arm of its `[bus]` IDs ([`DriverArm::connect`]:
/// every servo pinged, the modes set; nothing moves), saying on `out` what it set.
///
/// # Errors
/// The port cannot be found or opened, or servos are missing or of another model.
pub fn open_arm(
    cfg: &StationConfig,
    bus: Option<&Path>,
    out: &mut dyn Write,
) -> Result<DriverArm<SerialPort>, StationError> {
    let bus_path = match (bus, &cfg.bus.path) {
        (Some(p), _) => Some(p.to_path_buf()),
        (None, BusPath::Path(p)) => Some(p.clone()),
        (None, BusPath::Auto) => None,
    };
    let port = SerialPort::open(bus_path.as_deref(), cfg.bus.baud)?;
    if let Some(w) = port.latency_warning() {
        let _ = writeln!(out, "{w}");
    }
    connect_arm(cfg, port, out)
}

/// Makes Ctrl-C set the returned flag instead of killing the process, so the loop that
/// reads it can stop the arm first; says on `out` when the handler cannot be installed.
pub fn stop_on_ctrl_c(out: &mut dyn Write) -> &'static AtomicBool {
    let handler = nix::sys::signal::SigAction::new(
        nix::sys::signal::SigHandler::Handler(on_signal),
        nix::sys::signal::SaFlags::empty(),
        nix::sys::signal::SigSet::empty(),
    );
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    if let Err(e) =
        unsafe { nix::sys::signal::sigaction(nix::sys::signal::Signal::SIGINT, &handler) }
    {
        let _ = writeln!(out, "warning: Ctrl-C handler not installed ({e}); Ctrl-C will kill the station without stopping the arm");
    }
    &STOP
}

/// Opens the V4L2 camera `camera` (default: the config's `camera.device`) as the config
/// asks, and says what was negotiated on `out`.
///
/// # Errors
/// The camera cannot be opened, with what to check.
pub fn open_camera(
    cfg: &StationConfig,
    camera: Option<&Path>,
    out: &mut dyn Write,
) -> Result<Camera, StationError> {
    let path = camera.unwrap_or(&cfg.camera.device);
    let camera = Camera::open(path, &cfg.camera_request())?;
    let n = camera.negotiated();
    let _ = writeln!(
        out,
        "camera {} ({}): {:?} {}x{} (asked {}x{})",
        path.display(),
        camera.card(),
        n.format,
        n.width,
        n.height,
        n.requested.0,
        n.requested.1
    );
    Ok(camera)
}

/// The recogniser of the config's `[recognizer]` settings with the landmark net `net`
/// installed, as `run`, `sim` and `calibrate` use it; says which stages run on `out`.
///
/// # Errors
/// [`StationError::Recognizer`] for settings out of range (a config read by
/// [`StationConfig::load`] has had them checked already).
pub fn make_recognizer(
    cfg: &StationConfig,
    net: Option<LandmarkNet>,
    out: &mut dyn Write,
) -> Result<Recognizer, StationError> {
    let mut recognizer = Recognizer::new(cfg.recognizer)?;
    recognizer.set_landmark_net(net);
    let _ = writeln!(
        out,
        "recogniser: {}",
        if recognizer.uses_landmarks() {
            "classical candidates checked by the hand landmark model"
        } else {
            "classical stage only (no landmark model)"
        }
    );
    Ok(recognizer)
}

/// Installs the calibration `run` and `sim` use: the file `flag` (`--skin-calibration`)
/// names, else the config's `[skin] calibration`, else none (the population prior); says
/// which on `out`.
///
/// # Errors
/// A named file that is missing or unusable ([`load_calibration`]).
pub fn use_skin_calibration(
    recognizer: &mut Recognizer,
    flag: Option<&Path>,
    cfg: &StationConfig,
    out: &mut dyn Write,
) -> Result<(), CalibrationError> {
    let Some(path) = flag.or(cfg.skin.calibration.as_deref()) else {
        recognizer.clear_calibration();
        let _ = writeln!(
            out,
            "skin model: population prior ({}); `hrc-station calibrate` fits it to the operator",
            describe(&recognizer.base_skin_model())
        );
        return Ok(());
    };
    let model = load_calibration(path)?;
    recognizer
        .load_calibration(model)
        .map_err(|error| CalibrationError::BadModel {
            path: path.to_path_buf(),
            error,
        })?;
    let _ = writeln!(
        out,
        "skin model: operator calibration {} ({})",
        path.display(),
        describe(&model)
    );
    Ok(())
}

/// A reference loaded for a run: the file it came from (`None`: taken in this run).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoadedReference {
    /// The file, if it came from one.
    pub path: Option<PathBuf>,
    /// The frame.
    pub reference: Reference,
}

/// Loads the reference `run` and `sim` use from `path` (the flag, else the config's
/// `[camera] background`), before any hardware is touched; `None` when no file is named.
///
/// # Errors
/// A named file that is missing or not a readable PNG ([`load_reference`]).
pub fn load_for_run(path: Option<&Path>) -> Result<Option<LoadedReference>, BackgroundError> {
    path.map(|p| {
        load_reference(p).map(|reference| LoadedReference {
            path: Some(p.to_path_buf()),
            reference,
        })
    })
    .transpose()
}

/// Gives the recogniser the reference (or, with `None`, reads frames without one) for
/// frames of `frame` size, and says which on `out`: the one path of `run` and `sim`.
///
/// # Errors
/// [`BackgroundError::WrongSize`] when the reference is of another size than the frames.
pub fn use_background(
    recognizer: &mut Recognizer,
    loaded: Option<&LoadedReference>,
    frame: (u32, u32),
    out: &mut dyn Write,
) -> Result<(), BackgroundError> {
    let Some(loaded) = loaded else {
        recognizer.clear_background();
        let _ = writeln!(
            out,
            "reference of the empty scene: none (`hrc-station background` takes one; it keeps \
             skin-coloured walls and wood apart from the hand)"
        );
        return Ok(());
    };
    let r = &loaded.reference;
    let name = loaded.path.as_ref().map_or_else(
        || "(taken in this run)".to_owned(),
        |p| p.display().to_string(),
    );
    if (r.width, r.height) != frame {
        return Err(BackgroundError::WrongSize {
            path: loaded.path.clone().unwrap_or_else(|| PathBuf::from(name)),
            found: (r.width, r.height),
            expected: frame,
        });
    }
    let view = r.view().map_err(|e| BackgroundError::Decode {
        path: PathBuf::from(&name),
        message: e.to_string(),
    })?;
    recognizer.set_background(&view);
    let _ = writeln!(
        out,
        "reference of the empty scene: {name} ({}×{}); only what changed since it can be skin",
        r.width, r.height
    );
    Ok(())
}

/// The reference of the empty scene named by `flag` (`--background`), else by the config's
/// `[camera] background`, read and checked; `None` when neither names one.
///
/// # Errors
/// A named file that is missing or unusable, with what to do.
pub fn reference_for(
    cfg: &StationConfig,
    flag: Option<&Path>,
) -> Result<Option<LoadedReference>, StationError> {
    Ok(load_for_run(flag.or(cfg.camera.background.as_deref()))?)
}

/// Opens the inspection log at `path` for appending, saying on `out` what it warns of (a
/// torn last line after a power cut) and how many records it already holds.
///
/// # Errors
/// The log cannot be read, is not an inspection log, or cannot be opened for appending.
pub fn open_log(path: &Path, out: &mut dyn Write) -> Result<(InspectionLog, usize), StationError> {
    let (log, existing) = InspectionLog::open(path)?;
    for w in existing.warnings(path) {
        let _ = writeln!(out, "warning: {w}");
    }
    Ok((log, existing.records.len()))
}

/// Connects the arm of the config's `[bus]` IDs on `port` ([`DriverArm::connect`]: every
/// servo pinged, the modes set; nothing moves), saying on `out` what it set.
///
/// # Errors
/// Servos missing or of another model.
pub fn connect_arm<P: Port>(
    cfg: &StationConfig,
    port: P,
    out: &mut dyn Write,
) -> Result<DriverArm<P>, StationError> {
    let ids = ArmIds {
        joints: cfg.bus.joint_ids,
        gripper: cfg.bus.gripper_id,
    };
    let (arm, notes) = DriverArm::connect(
        Driver::new(port),
        ids,
        cfg.planner.limits.clone(),
        cfg.planner.drive_profile,
    )?;
    for n in notes {
        let _ = writeln!(out, "{n}");
    }
    Ok(arm)
}
