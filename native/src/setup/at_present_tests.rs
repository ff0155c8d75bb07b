//! The set-up's arm-moving sequence ([`super::arm::at_present`]) on the simulated bus, on
//! simulated time: `background --move-arm` with a synthetic empty room, `calibrate
//! --move-arm` with a synthetic operator, and every way the arm can be stopped.

use crate::config::StationConfig;
use crate::error::{arm_error, BackgroundError, CalibrationError, PALM_INSTRUCTION};
use crate::setup::arm::ArmMover;
use crate::setup::palm::{calibrate_at_present, PalmCalibration, PalmOptions, DEFAULT_PALM_FRAMES};
use crate::setup::palm_file::load_calibration;
use crate::setup::reference::{capture_at_present, CaptureOptions, DEFAULT_REFERENCE_FRAMES};
use crate::setup::reference_file::load_reference;
use crate::setup::testing::{
    defaults, near, palm, poses, sim_arm, stopped_by_the_overload, temp_dir, tolerance, AlertOnWay,
    Scenes, SharedBus, REST,
};
use crate::station::{FrameRef, FrameSource, StationError};
use hrc_core::planner::{Fault, LayoutError, Mode, Target};
use hrc_core::pose::Pose;
use hrc_core::recognizer::Recognizer;
use hrc_core::servo::control_table::xm430;
use hrc_core::synth::{render, render_background, Difficulty, SceneSpec};
use hrc_core::time::Millis;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// A 20 fps camera on the empty synthetic room that notes where the servos are at the
/// first frame it is asked for; frame `hand_at` (of those asked for) has a hand in it,
/// and from frame `stop_at` on it pulls the bus cable or presses Ctrl-C.
struct RoomCamera<'a> {
    room: SceneSpec,
    bus: SharedBus,
    frame: u64,
    wanted: u32,
    at_first: Option<Vec<i32>>,
    hand_at: Option<u32>,
    unplug_at: Option<u32>,
    ctrl_c: Option<(u32, &'a AtomicBool)>,
    /// At this frame, arm the bus's alert for the way to a goal.
    alert_after: Option<(u32, AlertOnWay)>,
    buf: Vec<u8>,
}

fn room_camera<'a>(bus: &SharedBus) -> RoomCamera<'a> {
    RoomCamera {
        room: SceneSpec::sample(31, Some(Pose::M5), 160, 120, Difficulty::Typical),
        bus: bus.clone(),
        frame: 0,
        wanted: 0,
        at_first: None,
        hand_at: None,
        unplug_at: None,
        ctrl_c: None,
        alert_after: None,
        buf: Vec::new(),
    }
}

impl FrameSource for RoomCamera<'_> {
    fn next_frame(
        &mut self,
        _now: Millis,
        want: bool,
    ) -> Result<Option<FrameRef<'_>>, StationError> {
        self.frame += 1;
        if !want {
            return Ok(None);
        }
        self.wanted += 1;
        if self.at_first.is_none() {
            self.at_first = Some(self.bus.ticks());
        }
        if self.unplug_at == Some(self.wanted) {
            self.bus.switches.disconnected.set(true);
        }
        if let Some((at, alert)) = self.alert_after {
            if at == self.wanted {
                self.bus.alert_on_way_to.set(Some(alert));
            }
        }
        if let Some((at, flag)) = self.ctrl_c {
            if at == self.wanted {
                flag.store(true, Ordering::SeqCst);
            }
        }
        let mut spec = self.room.clone();
        spec.seed = 1000 + self.frame;
        if self.hand_at == Some(self.wanted) {
            render(&spec, &mut self.buf);
        } else {
            render_background(&spec, &mut self.buf);
        }
        Ok(Some(FrameRef {
            data: &self.buf,
            width: 160,
            height: 120,
        }))
    }

    fn frame_interval_ms(&self) -> u64 {
        50
    }
}

#[test]
fn move_arm_takes_the_picture_at_the_present_pose_and_parks_the_arm_home() {
    let cfg = defaults();
    let (home, present) = poses(&cfg);
    let (arm, bus, mut clock) = sim_arm(&cfg);
    // Where the arm starts, home and present are far apart: the checks below mean it.
    let start = bus.ticks();
    assert!(near(&start[..4], REST, 0), "{start:?}");
    for (a, b) in [(REST, present), (REST, home), (home, present)] {
        assert!(!near(&a.to_ticks(), b, 300), "{a:?} {b:?}");
    }
    let mut mover = ArmMover::new(&cfg, arm, None).unwrap();
    let mut camera = room_camera(&bus);
    let dir = temp_dir("move-arm");
    let file = dir.join("empty.png");
    let mut out = Vec::new();
    let opts = CaptureOptions::default();
    let cap =
        capture_at_present(&mut mover, &mut camera, &mut clock, &opts, &file, &mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    // At the first frame of the capture (the settle delay's frames are not asked for),
    // the simulated servos themselves are at the present pose.
    let first = camera.at_first.clone().unwrap();
    assert!(
        near(&first[..4], present, tolerance(&cfg)),
        "{first:?} vs {:?}",
        present.to_ticks()
    );
    assert_eq!(camera.wanted, DEFAULT_REFERENCE_FRAMES);
    // Home again, torque off, as `run` leaves the arm.
    let end = bus.ticks();
    assert!(near(&end[..4], home, tolerance(&cfg)), "{end:?}");
    assert_eq!(bus.torque(), [false; 5]);
    assert_eq!(mover.planner().mode(), Mode::Stopped);
    assert_eq!(load_reference(&file).unwrap(), cap.reference);
    assert!(
        text.contains("arm: at its present pose and still"),
        "{text}"
    );
    assert!(text.contains("arm: home, torque off"), "{text}");
    // Stopped: no more moves.
    let e = mover
        .move_to(Target::Present, &mut clock, &mut Vec::new())
        .unwrap_err();
    assert!(
        matches!(
            e,
            BackgroundError::NotTaken {
                mode: Mode::Stopped,
                ..
            }
        ),
        "{e:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_servo_alert_on_the_way_to_the_present_pose_stops_the_arm_and_writes_nothing() {
    let cfg = defaults();
    let (_, present) = poses(&cfg);
    let (e, bus, text, wanted) = failing(
        "alert",
        |bus, _| bus.alert_on_way_to.set(Some((present.to_ticks(), 12))),
        None,
    );
    let StationError::Background(BackgroundError::Arm {
        target: Target::Present,
        fault: Fault::ServoAlert { hardware_error, .. },
    }) = &e
    else {
        panic!("expected a servo alert on the way to Present, got {e:?}");
    };
    assert_eq!(wanted, 0, "no frame was taken");
    stopped_by_the_overload(&cfg, &bus, hardware_error, &e.to_string());
    assert!(text.contains("no reference was taken"), "{text}");
}

#[test]
fn a_lost_bus_or_ctrl_c_during_the_capture_stops_the_arm_and_writes_nothing() {
    let cfg = defaults();
    let (_, present) = poses(&cfg);
    let (e, _, text, wanted) = failing("unplug", |_, cam| cam.unplug_at = Some(3), None);
    assert!(
        matches!(
            e,
            StationError::Background(BackgroundError::Arm {
                target: Target::Present,
                fault: Fault::BusLost
            })
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("U2D2's USB cable"), "{e}");
    assert!(wanted < DEFAULT_REFERENCE_FRAMES, "{wanted}");
    assert!(text.contains("no reference was written"), "{text}");
    let stop = AtomicBool::new(false);
    let (e, bus, _, wanted) = failing(
        "ctrl-c",
        |_, cam| cam.ctrl_c = Some((4, &stop)),
        Some(&stop),
    );
    assert!(
        matches!(
            e,
            StationError::Background(BackgroundError::Interrupted {
                target: Target::Present
            })
        ),
        "{e:?}"
    );
    assert_eq!(wanted, 4);
    // Held where it was (at the present pose), torque on: not dropped, not sent home.
    assert!(near(&bus.ticks()[..4], present, tolerance(&cfg)));
    assert_eq!(bus.torque(), [true; 5]);
}

#[test]
fn a_fault_on_the_way_home_after_the_capture_keeps_the_picture_and_says_so() {
    let cfg = defaults();
    let (home, present) = poses(&cfg);
    let (arm, bus, mut clock) = sim_arm(&cfg);
    let mut mover = ArmMover::new(&cfg, arm, None).unwrap();
    let mut camera = room_camera(&bus);
    camera.alert_after = Some((DEFAULT_REFERENCE_FRAMES, (home.to_ticks(), 13)));
    let dir = temp_dir("way-home");
    let file = dir.join("empty.png");
    let mut out = Vec::new();
    let opts = CaptureOptions::default();
    let e = capture_at_present(&mut mover, &mut camera, &mut clock, &opts, &file, &mut out)
        .unwrap_err();
    assert!(
        matches!(
            e,
            StationError::Background(BackgroundError::Arm {
                target: Target::Home,
                fault: Fault::ServoAlert { .. }
            })
        ),
        "{e:?}"
    );
    // Stopped between the present pose and home; the picture (taken at the present
    // pose, the arm still) is written.
    let end = bus.ticks();
    assert!(!near(&end[..4], home, tolerance(&cfg)), "{end:?}");
    assert!(!near(&end[..4], present, tolerance(&cfg)), "{end:?}");
    assert!(load_reference(&file).is_ok());
    let text = String::from_utf8(out).unwrap();
    assert!(text.contains("written to"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_refused_capture_still_takes_the_arm_home_and_writes_nothing() {
    let cfg = defaults();
    let (home, _) = poses(&cfg);
    let (e, bus, text, _) = failing("hand", |_, cam| cam.hand_at = Some(5), None);
    assert!(
        matches!(
            e,
            StationError::Background(BackgroundError::Moving { frame: 5, .. })
        ),
        "{e:?}"
    );
    assert!(near(&bus.ticks()[..4], home, tolerance(&cfg)));
    assert_eq!(bus.torque(), [false; 5]);
    assert!(text.contains("arm: home, torque off"), "{text}");
}

#[test]
fn a_present_pose_outside_the_limits_is_refused_before_anything_is_sent_to_the_arm() {
    let mut cfg = defaults();
    cfg.layout.present.x_mm = 600.0;
    let (arm, bus, _) = sim_arm(&cfg);
    let before = (
        bus.instructions(),
        bus.ticks(),
        bus.items(&xm430::GOAL_POSITION),
    );
    let e = ArmMover::new(&cfg, arm, None).err().unwrap();
    assert!(
        matches!(
            e,
            StationError::Layout(LayoutError::Unreachable {
                entry: Target::Present,
                ..
            })
        ),
        "{e:?}"
    );
    let after = (
        bus.instructions(),
        bus.ticks(),
        bus.items(&xm430::GOAL_POSITION),
    );
    assert_eq!(after, before);
    assert_eq!(bus.torque(), [false; 5]);
    // A station.toml with it is refused when it is read, before any hardware.
    let text = "[layout.present]\nx_mm = 600.0\ny_mm = 0.0\nz_mm = 200.0\npitch_deg = 0.0\n";
    let e = StationConfig::from_toml(Path::new("station.toml"), text).unwrap_err();
    assert!(e.to_string().contains("layout.present"), "{e}");
}

/// [`Scenes`] that notes where the servos are at its first frame and, from frame
/// `unplug_at` on, pulls the bus cable.
struct ArmCamera {
    scenes: Scenes,
    bus: SharedBus,
    frames: u32,
    at_first: Option<Vec<i32>>,
    unplug_at: Option<u32>,
}

impl ArmCamera {
    fn new(bus: &SharedBus, scenes: Scenes) -> ArmCamera {
        ArmCamera {
            scenes,
            bus: bus.clone(),
            frames: 0,
            at_first: None,
            unplug_at: None,
        }
    }
}

impl FrameSource for ArmCamera {
    fn next_frame(
        &mut self,
        now: Millis,
        want: bool,
    ) -> Result<Option<FrameRef<'_>>, StationError> {
        self.frames += 1;
        if self.at_first.is_none() {
            self.at_first = Some(self.bus.ticks());
        }
        if self.unplug_at == Some(self.frames) {
            self.bus.switches.disconnected.set(true);
        }
        self.scenes.next_frame(now, want)
    }

    fn frame_interval_ms(&self) -> u64 {
        self.scenes.frame_interval_ms()
    }
}

/// What [`calibrate_at_present`] did on a fresh simulated arm (at [`REST`]).
struct Outcome {
    result: Result<PalmCalibration, StationError>,
    recognizer: Recognizer,
    camera: ArmCamera,
    bus: SharedBus,
    mover_mode: Mode,
    file: PathBuf,
    text: String,
}

impl Outcome {
    /// The error it ended with.
    fn error(&self) -> &StationError {
        match &self.result {
            Err(e) => e,
            Ok(cal) => panic!("expected an error, got {cal:?}"),
        }
    }
}

/// Runs `calibrate --move-arm` on `scenes`, the camera and bus set up by `prepare`,
/// writing into the temporary directory `name` (removed by the caller).
fn at_present_on(
    name: &str,
    scenes: Scenes,
    opts: &PalmOptions,
    prepare: impl FnOnce(&mut ArmCamera),
) -> Outcome {
    let cfg = defaults();
    let (arm, bus, mut clock) = sim_arm(&cfg);
    assert!(near(&bus.ticks()[..4], REST, 0));
    let mut mover = ArmMover::new(&cfg, arm, None).unwrap();
    let mut camera = ArmCamera::new(&bus, scenes);
    prepare(&mut camera);
    let file = temp_dir(&format!("palm-{name}")).join("skin.json");
    let mut recognizer = Recognizer::default();
    let mut out = Vec::new();
    let result = calibrate_at_present(
        &mut mover,
        &mut camera,
        &mut clock,
        &mut recognizer,
        opts,
        &file,
        &mut out,
    );
    Outcome {
        result,
        recognizer,
        camera,
        bus,
        mover_mode: mover.planner().mode(),
        file,
        text: String::from_utf8(out).unwrap(),
    }
}

fn palm_scenes() -> Scenes {
    let spec = palm(40, None);
    Scenes::new(spec.clone(), vec![Some(spec)])
}

#[test]
fn move_arm_waits_for_the_palm_at_the_present_pose_and_parks_the_arm_home() {
    let cfg = defaults();
    let (home, present) = poses(&cfg);
    for (a, b) in [(REST, present), (REST, home), (home, present)] {
        assert!(!near(&a.to_ticks(), b, 300), "{a:?} {b:?}");
    }
    let o = at_present_on("move-arm", palm_scenes(), &PalmOptions::default(), |_| {});
    let cal = o.result.unwrap();
    // At the first frame of the palm wait the simulated servos are at the present pose.
    let first = o.camera.at_first.clone().unwrap();
    assert!(
        near(&first[..4], present, tolerance(&cfg)),
        "{first:?} vs {:?}",
        present.to_ticks()
    );
    assert_eq!(cal.frames, DEFAULT_PALM_FRAMES);
    assert_eq!(o.camera.frames, DEFAULT_PALM_FRAMES);
    assert_eq!(o.recognizer.calibration(), Some(cal.model));
    // Home again, torque off, as `run` leaves the arm; the file loads back.
    let end = o.bus.ticks();
    assert!(near(&end[..4], home, tolerance(&cfg)), "{end:?}");
    assert_eq!(o.bus.torque(), [false; 5]);
    assert_eq!(o.mover_mode, Mode::Stopped);
    assert_eq!(load_calibration(&o.file).unwrap(), cal.model);
    for line in [
        "arm: moving to its present pose (layout.present)",
        "arm: at its present pose and still. Skin calibration: hold your open palm",
        "skin model calibrated on the palm",
        "arm: home, torque off",
        "written to",
    ] {
        assert!(o.text.contains(line), "{line}: {}", o.text);
    }
    let _ = std::fs::remove_dir_all(o.file.parent().unwrap());
}

#[test]
fn a_servo_alert_on_the_way_stops_the_palm_wait_and_writes_nothing() {
    let cfg = defaults();
    let (_, present) = poses(&cfg);
    let o = at_present_on("alert", palm_scenes(), &PalmOptions::default(), |cam| {
        cam.bus.alert_on_way_to.set(Some((present.to_ticks(), 12)));
    });
    let e = o.error();
    let StationError::Calibration(CalibrationError::Arm {
        target: Target::Present,
        fault: Fault::ServoAlert { hardware_error, .. },
    }) = e
    else {
        panic!("expected a servo alert on the way to Present, got {e:?}");
    };
    assert_eq!(o.camera.frames, 0, "no frame was read");
    assert!(!o.file.exists());
    assert_eq!(o.recognizer.calibration(), None);
    stopped_by_the_overload(&cfg, &o.bus, hardware_error, &e.to_string());
    assert!(
        o.text.contains("no skin calibration was taken"),
        "{}",
        o.text
    );
    let _ = std::fs::remove_dir_all(o.file.parent().unwrap());
}

#[test]
fn a_lost_bus_during_the_palm_wait_stops_it_and_writes_nothing() {
    let cfg = defaults();
    let (_, present) = poses(&cfg);
    // No palm: only the arm's fault can end the wait before its 20 s.
    let room = Scenes::new(palm(41, None), vec![None]);
    let o = at_present_on("unplug", room, &PalmOptions::default(), |cam| {
        cam.unplug_at = Some(3);
    });
    let e = o.error();
    assert!(
        matches!(
            e,
            StationError::Calibration(CalibrationError::Arm {
                target: Target::Present,
                fault: Fault::BusLost
            })
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("U2D2's USB cable"), "{e}");
    // Stopped within a few status polls of the cable pulled, long before the time-out.
    assert!(o.camera.frames < 20, "{}", o.camera.frames);
    assert!(!o.file.exists());
    assert!(near(&o.bus.ticks()[..4], present, tolerance(&cfg)));
    assert!(
        o.text.contains("no skin calibration was written"),
        "{}",
        o.text
    );
    assert!(!o.text.contains("going home"), "{}", o.text);
    let _ = std::fs::remove_dir_all(o.file.parent().unwrap());
}

#[test]
fn a_time_out_at_the_present_pose_parks_the_arm_and_writes_nothing() {
    let cfg = defaults();
    let (home, _) = poses(&cfg);
    let room = Scenes::new(palm(41, None), vec![None]);
    let opts = PalmOptions {
        frames: 4,
        timeout_ms: 2000,
    };
    let o = at_present_on("timeout", room, &opts, |_| {});
    let e = o.error();
    assert!(
        matches!(
            e,
            StationError::Calibration(CalibrationError::TimedOut {
                needed: 4,
                timeout_ms: 2000,
                frames: 40,
                ..
            })
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains(PALM_INSTRUCTION), "{e}");
    assert!(!o.file.exists());
    assert!(near(&o.bus.ticks()[..4], home, tolerance(&cfg)));
    assert_eq!(o.bus.torque(), [false; 5]);
    assert_eq!(o.mover_mode, Mode::Stopped);
    assert!(o.text.contains("arm: home, torque off"), "{}", o.text);
    assert!(!o.text.contains("written to"), "{}", o.text);
    let _ = std::fs::remove_dir_all(o.file.parent().unwrap());
}

#[test]
fn the_arms_stops_name_calibrate() {
    let target = Target::Present;
    let msg = CalibrationError::Interrupted { target }.to_string();
    assert!(msg.contains("hrc-station calibrate --move-arm"), "{msg}");
    assert!(msg.contains("holds where it stopped"), "{msg}");
    let e = arm_error(BackgroundError::Interrupted { target }.into());
    assert!(
        matches!(
            e,
            StationError::Calibration(CalibrationError::Interrupted {
                target: Target::Present
            })
        ),
        "{e:?}"
    );
    let fault = Fault::StatusTimeout;
    let background = BackgroundError::Arm {
        target,
        fault: fault.clone(),
    }
    .to_string();
    let e = arm_error(
        BackgroundError::Arm {
            target,
            fault: fault.clone(),
        }
        .into(),
    );
    assert!(
        matches!(
            &e,
            StationError::Calibration(CalibrationError::Arm { fault: f, .. }) if *f == fault
        ),
        "{e:?}"
    );
    assert_eq!(e.to_string(), background);
}

/// Runs `capture_at_present` on a fresh simulated arm set up by `prepare`; returns the
/// error, the bus, what was printed, and the frames asked for. The file must not exist.
fn failing<'a>(
    name: &str,
    prepare: impl FnOnce(&SharedBus, &mut RoomCamera<'a>),
    stop: Option<&'a AtomicBool>,
) -> (StationError, SharedBus, String, u32) {
    let cfg = defaults();
    let (arm, bus, mut clock) = sim_arm(&cfg);
    let mut mover = ArmMover::new(&cfg, arm, stop).unwrap();
    let mut camera = room_camera(&bus);
    prepare(&bus, &mut camera);
    let dir = temp_dir(name);
    let file = dir.join("empty.png");
    let mut out = Vec::new();
    let opts = CaptureOptions::default();
    let e = capture_at_present(&mut mover, &mut camera, &mut clock, &opts, &file, &mut out)
        .unwrap_err();
    assert!(!file.exists(), "{name}: a file was written");
    let _ = std::fs::remove_dir_all(&dir);
    (e, bus, String::from_utf8(out).unwrap(), camera.wanted)
}
