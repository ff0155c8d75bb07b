//! The operator's skin calibration, taken: frames are read until the operator has held an
//! open palm for a number of frames in a row, and the recogniser's skin model is fitted to
//! the pixels of a square in that palm. [`calibrate_on_palm`] reads through the station's
//! [`FrameSource`] and [`Clock`], so the camera of `hrc-station calibrate` and the synthetic
//! operator of `sim --calibrate` run the same routine; [`calibrate_at_present`] runs it at
//! the arm's present pose ([`super::arm::at_present`]), where the reference of the empty
//! scene was taken.

use crate::bus::serial::Port;
use crate::error::{arm_error, CalibrationError, PALM_INSTRUCTION};
use crate::setup::arm::{at_present, ArmMover};
use crate::setup::palm_file::{describe, save_calibration};
use crate::station::{Clock, FrameSource, StationError};
use hrc_core::image::skin::ChromaGaussian;
use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::pose::Pose;
use hrc_core::recognizer::{Hand, Observation, Recognizer};
use std::io::Write;
use std::path::Path;

/// Open-palm frames in a row before the palm is sampled: about half a second at 20 fps, so
/// a hand passing through the picture is not taken for the operator's palm.
pub const DEFAULT_PALM_FRAMES: u32 = 10;

/// How long the operator has to show the palm, s.
pub const DEFAULT_TIMEOUT_S: u64 = 20;

/// Side of the sampled square in palm radii: it stays inside the palm, off the fingers'
/// gaps and the background.
pub const PALM_SQUARE_SIDE: f32 = 1.2;

/// How [`calibrate_on_palm`] waits for the palm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PalmOptions {
    /// Open-palm frames in a row before the palm is sampled.
    pub frames: u32,
    /// Give up after this long, ms.
    pub timeout_ms: u64,
}

impl Default for PalmOptions {
    fn default() -> Self {
        PalmOptions {
            frames: DEFAULT_PALM_FRAMES,
            timeout_ms: DEFAULT_TIMEOUT_S * 1000,
        }
    }
}

/// A calibration taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PalmCalibration {
    /// The operator's skin model (now the recogniser's calibration).
    pub model: ChromaGaussian,
    /// The population prior it replaces.
    pub prior: ChromaGaussian,
    /// The square sampled, `[xmin, ymin, xmax, ymax]` in frame pixels, inclusive.
    pub region: [u32; 4],
    /// Frames read.
    pub frames: u32,
    /// How long it took, ms.
    pub took_ms: u64,
    /// Whether the palm was found with the white balance off (see [`calibrate_on_palm`]).
    pub found_unbalanced: bool,
}

/// The square of side [`PALM_SQUARE_SIDE`] palm radii around the palm centre, clipped to a
/// `width × height` frame.
#[must_use]
pub fn palm_square(hand: &Hand, width: u32, height: u32) -> [u32; 4] {
    let [cx, cy] = hand.palm_centre;
    let half = 0.5 * PALM_SQUARE_SIDE * hand.palm_radius;
    // `as` saturates (and maps NaN to 0), so the corners always lie in the frame.
    let clip = |v: f32, size: u32| v.clamp(0.0, size.saturating_sub(1) as f32) as u32;
    [
        clip(cx - half, width),
        clip(cy - half, height),
        clip(cx + half, width),
        clip(cy + half, height),
    ]
}

/// Reads frames from `source` until the recogniser has read an open palm (five fingers,
/// [`Pose::M5`]) with a located hand on `opts.frames` frames in a row, then calibrates it on
/// the square around that palm's centre ([`palm_square`]). Starts from the population prior,
/// so a stale calibration cannot hide the palm; on success the recogniser keeps the new one.
///
/// A frame in which no palm is read gets a second look with the white balance off: in a
/// room of one warm colour (a terracotta wall, wood panels) balancing the frame to grey
/// turns a pale hand cyan, where the prior cannot see it. The palm is still sampled as the
/// station reads (balanced), so that calibration takes with a reference of the empty scene
/// (the changed pixels, whatever their colour) and is refused without one, with a message
/// that says to take the reference first.
///
/// # Errors
/// [`CalibrationError::TimedOut`] after `opts.timeout_ms`, or the source's failure.
pub fn calibrate_on_palm<F: FrameSource, C: Clock>(
    source: &mut F,
    clock: &mut C,
    recognizer: &mut Recognizer,
    opts: &PalmOptions,
) -> Result<PalmCalibration, StationError> {
    recognizer.clear_calibration();
    recognizer.reset_tracking();
    let prior = recognizer.base_skin_model();
    let need = opts.frames.max(1);
    let start = clock.now();
    let deadline = start.plus(opts.timeout_ms);
    let (mut frames, mut run, mut longest, mut refused) = (0u32, 0u32, 0u32, 0u32);
    let mut refused_unbalanced = 0u32;
    let mut unbalanced = recognizer.config().white_balance.then(|| {
        let mut second = recognizer.clone();
        second.set_white_balance(false);
        second
    });
    // Whether the palm of the current run was seen only with the white balance off.
    let mut run_unbalanced = false;
    loop {
        let now = clock.now();
        if now >= deadline {
            return Err(CalibrationError::TimedOut {
                needed: need,
                timeout_ms: opts.timeout_ms,
                frames,
                longest,
                refused,
                refused_unbalanced,
                against_reference: recognizer.has_background(),
            }
            .into());
        }
        if let Some(f) = source.next_frame(now, true)? {
            if let Ok(view) = ImageView::packed(f.data, f.width, f.height, PixelFormat::Rgb8) {
                frames += 1;
                let open_palm = |obs: &Observation| match (obs.pose, &obs.hand) {
                    (Some(Pose::M5), Some(hand)) => Some(palm_square(hand, f.width, f.height)),
                    _ => None,
                };
                let mut palm = open_palm(recognizer.process(&view));
                let mut seen_unbalanced = false;
                if let (None, Some(second)) = (palm, unbalanced.as_mut()) {
                    palm = open_palm(second.process(&view));
                    seen_unbalanced = palm.is_some();
                }
                run_unbalanced = match (palm, run) {
                    (None, _) => false,
                    (Some(_), 0) => seen_unbalanced,
                    (Some(_), _) => run_unbalanced || seen_unbalanced,
                };
                run = palm.map_or(0, |_| run + 1);
                longest = longest.max(run);
                if let (Some(region), true) = (palm, run >= need) {
                    if let Some(model) = recognizer.calibrate(&view, region) {
                        return Ok(PalmCalibration {
                            model,
                            prior,
                            region,
                            frames,
                            took_ms: clock.now().since(start),
                            found_unbalanced: run_unbalanced,
                        });
                    }
                    refused += 1;
                    refused_unbalanced += u32::from(run_unbalanced);
                    run = 0;
                }
            }
        }
        // At least 1 ms, so simulated time moves on even for a source with no interval; a
        // camera's frame has already taken longer than that to arrive.
        clock.sleep_until(now.plus(source.frame_interval_ms().max(1)));
    }
}

/// Prints a calibration taken, next to the prior.
pub fn report_calibration(out: &mut dyn Write, cal: &PalmCalibration) {
    let _ = writeln!(
        out,
        "skin model calibrated on the palm (square {:?}, after {} frames, {:.1} s):\n  \
         operator  {}\n  prior     {}",
        cal.region,
        cal.frames,
        cal.took_ms as f64 / 1000.0,
        describe(&cal.model),
        describe(&cal.prior)
    );
    if cal.found_unbalanced {
        let _ = writeln!(
            out,
            "  (the palm was found with the white balance off: the room is of one warm \
             colour, and balanced to grey the hand is nearly neutral)"
        );
    }
}

/// Prints the calibration and writes it to `file`.
pub(crate) fn keep_calibration(
    out: &mut dyn Write,
    cal: &PalmCalibration,
    file: &Path,
) -> Result<(), CalibrationError> {
    report_calibration(out, cal);
    save_calibration(file, &cal.model)?;
    let _ = writeln!(out, "written to {}", file.display());
    Ok(())
}

/// `calibrate --move-arm` on any bus, frame source and clock (the U2D2, camera and wall
/// clock, or the simulated ones): [`at_present`] with the palm waited for and sampled there
/// ([`calibrate_on_palm`], the servos watched between frames) and the calibration written
/// to `file`. A time-out (no open palm) sends the arm home all the same and writes nothing,
/// as does an arm that did not arrive or stopped (it stays where it stopped).
///
/// # Errors
/// [`CalibrationError::Arm`] and [`CalibrationError::Interrupted`] (the arm stopped where
/// it was), [`CalibrationError::TimedOut`], the source's failure, or the file.
pub fn calibrate_at_present<F: FrameSource, P: Port, C: Clock>(
    mover: &mut ArmMover<'_, P>,
    source: &mut F,
    clock: &mut C,
    recognizer: &mut Recognizer,
    opts: &PalmOptions,
    file: &Path,
    out: &mut dyn Write,
) -> Result<PalmCalibration, StationError> {
    at_present(
        mover,
        clock,
        "skin calibration",
        out,
        |mover, clock, out| {
            let _ = writeln!(out, "{}", announce(opts));
            calibrate_on_palm(&mut mover.watch(source, out), clock, recognizer, opts)
        },
        |cal, out| Ok(keep_calibration(out, cal, file)?),
    )
    .map_err(arm_error)
}

/// What the operator is asked, and for how long.
pub(crate) fn announce(opts: &PalmOptions) -> String {
    format!(
        "Skin calibration: {PALM_INSTRUCTION} (for {} frames in a row; giving up after {} s).",
        opts.frames,
        opts.timeout_ms / 1000
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::setup::testing::{palm, Scenes};
    use crate::station::SimClock;
    use hrc_core::image::skin::ycbcr;
    use hrc_core::pose::Pose;
    use hrc_core::synth::{render, render_with_mask, Rgb, SceneSpec};
    use hrc_core::time::Millis;

    /// Chroma of the skin as rendered where the calibration samples, white-balanced with
    /// the recogniser's `gains`: the mean colour of the noise-free frame's pixels fully
    /// covered by the hand, inside `region`.
    fn rendered_skin(spec: &SceneSpec, region: [u32; 4], gains: [f32; 3]) -> [f32; 2] {
        let mut clean = spec.clone();
        clean.noise_sigma = 0.0;
        let (mut rgb, mut mask) = (Vec::new(), Vec::new());
        render_with_mask(&clean, &mut rgb, &mut mask);
        let w = clean.effective_size().0 as usize;
        let (mut sum, mut n) = ([0u64; 3], 0u64);
        for y in region[1] as usize..=region[3] as usize {
            for x in region[0] as usize..=region[2] as usize {
                if mask[y * w + x] == 255 {
                    for c in 0..3 {
                        sum[c] += u64::from(rgb[(y * w + x) * 3 + c]);
                    }
                    n += 1;
                }
            }
        }
        assert!(n > 50, "{n} hand pixels in {region:?}");
        let mut rgb = [0u8; 3];
        for c in 0..3 {
            rgb[c] = (sum[c] as f32 / n as f32 * gains[c]).round().min(255.0) as u8;
        }
        let [_, cb, cr] = ycbcr(rgb);
        [f32::from(cb), f32::from(cr)]
    }

    fn distance(m: &ChromaGaussian, [cb, cr]: [f32; 2]) -> f32 {
        ((m.mean_cb - cb).powi(2) + (m.mean_cr - cr).powi(2)).sqrt()
    }

    fn run(
        source: &mut Scenes,
        opts: &PalmOptions,
    ) -> (Result<PalmCalibration, StationError>, Recognizer) {
        let mut r = Recognizer::default();
        let mut clock = SimClock::new(Millis(0));
        (calibrate_on_palm(source, &mut clock, &mut r, opts), r)
    }

    #[test]
    fn an_open_palm_calibrates_to_the_operators_skin() {
        // The synthetic renderer's skin tones, light to dark, and two off its locus.
        let tones = [
            Rgb::new(250, 224, 208),
            Rgb::new(238, 198, 172),
            Rgb::new(226, 174, 140),
            Rgb::new(200, 142, 106),
            Rgb::new(168, 112, 80),
            Rgb::new(128, 82, 56),
            Rgb::new(92, 60, 42),
            Rgb::new(64, 42, 32),
            Rgb::new(236, 196, 186),
            Rgb::new(210, 170, 120),
        ];
        for (seed, tone) in (40..).zip(tones) {
            let spec = palm(seed, Some(tone));
            let mut source = Scenes::new(spec.clone(), vec![Some(spec.clone())]);
            let (result, r) = run(&mut source, &PalmOptions::default());
            let cal = result.unwrap();
            assert_eq!(cal.prior, ChromaGaussian::PRIOR);
            assert_eq!(r.calibration(), Some(cal.model));
            assert!(cal.frames >= DEFAULT_PALM_FRAMES, "{}", cal.frames);
            let [x0, y0, x1, y1] = cal.region;
            assert!(
                x0 < x1 && y0 < y1 && x1 < 320 && y1 < 240,
                "{:?}",
                cal.region
            );
            let skin = rendered_skin(&spec, cal.region, r.observation().mask.gains);
            let (d, d_prior) = (distance(&cal.model, skin), distance(&cal.prior, skin));
            let what = format!(
                "seed {seed}, skin {tone:?}: rendered palm Cb/Cr {skin:?}, calibrated {}, \
                 {d:.1} away; prior {d_prior:.1} away",
                describe(&cal.model)
            );
            assert!(d < d_prior && d < 2.0, "{what}");
        }
    }

    #[test]
    fn the_palm_must_be_held_for_the_frames_in_a_row() {
        let spec = palm(40, None);
        let opts = PalmOptions {
            frames: 4,
            timeout_ms: 3000,
        };
        // The palm on every other frame: never four in a row.
        let mut source = Scenes::new(spec.clone(), vec![Some(spec.clone()), None]);
        let (result, r) = run(&mut source, &opts);
        let Err(StationError::Calibration(CalibrationError::TimedOut {
            needed,
            frames,
            longest,
            ..
        })) = result
        else {
            panic!("expected a time-out, got {result:?}");
        };
        assert_eq!((needed, longest), (4, 1));
        // 3 s at 20 fps.
        assert_eq!(frames, 60);
        assert_eq!(r.calibration(), None);
        // Three frames of no hand, then the palm: taken on the fourth palm frame.
        let mut source = Scenes::new(
            spec.clone(),
            vec![
                None,
                None,
                None,
                Some(spec.clone()),
                Some(spec.clone()),
                Some(spec.clone()),
                Some(spec),
            ],
        );
        let cal = run(&mut source, &opts).0.unwrap();
        assert_eq!(cal.frames, 7);
    }

    #[test]
    fn frames_without_a_hand_time_out_with_what_to_do() {
        let room = palm(41, None);
        let mut source = Scenes::new(room, vec![None]);
        let mut r = Recognizer::default();
        r.load_calibration(ChromaGaussian::PRIOR).unwrap();
        let mut clock = SimClock::new(Millis(0));
        let result = calibrate_on_palm(&mut source, &mut clock, &mut r, &PalmOptions::default());
        let Err(e @ StationError::Calibration(CalibrationError::TimedOut { .. })) = result else {
            panic!("expected a time-out, got {result:?}");
        };
        let msg = e.to_string();
        assert!(
            msg.contains("no open palm held for 10 frames in a row"),
            "{msg}"
        );
        assert!(msg.contains(PALM_INSTRUCTION), "{msg}");
        assert_eq!(clock.now(), Millis(20_000));
        // The old calibration is gone: the routine starts from the prior.
        assert_eq!(r.calibration(), None);
    }

    /// A pale operator in a terracotta room: balanced to grey, the palm is nearly cyan and
    /// the prior sees no hand. The second look, with the white balance off, finds the palm;
    /// against a reference of the empty room it is sampled as the station reads it.
    #[test]
    fn a_pale_palm_in_a_warm_room_is_found_unbalanced_and_taken_against_a_reference() {
        let (spec, room) = pale_palm_in(Rgb::new(160, 98, 72));
        let room = ImageView::packed(&room, 320, 240, PixelFormat::Rgb8).unwrap();
        let mut buf = Vec::new();
        render(&spec, &mut buf);
        let frame = ImageView::packed(&buf, 320, 240, PixelFormat::Rgb8).unwrap();
        // The balanced reading alone sees no open palm in this room.
        let mut r = Recognizer::default();
        r.set_background(&room);
        assert_ne!(r.process(&frame).pose, Some(Pose::M5));
        let mut source = Scenes::new(spec.clone(), vec![Some(spec.clone())]);
        let mut clock = SimClock::new(Millis(0));
        let cal = calibrate_on_palm(&mut source, &mut clock, &mut r, &PalmOptions::default())
            .expect("the palm is found unbalanced and taken");
        assert!(cal.found_unbalanced);
        assert!(r.config().white_balance, "the station still reads balanced");
        // Balanced, the palm's chroma is below neutral, as the calibration says.
        assert!(cal.model.mean_cr < 128.0, "{}", describe(&cal.model));
        let mut text = Vec::new();
        report_calibration(&mut text, &cal);
        let text = String::from_utf8(text).unwrap();
        assert!(text.contains("white balance off"), "{text}");
        // Calibrated, it reads the palm, balanced, against the reference.
        assert_eq!(r.process(&frame).pose, Some(Pose::M5));
        // Without the reference the wall is skin too: a time-out that says to take one.
        let mut r = Recognizer::default();
        let mut clock = SimClock::new(Millis(0));
        let result = calibrate_on_palm(&mut source, &mut clock, &mut r, &PalmOptions::default());
        let Err(e @ StationError::Calibration(CalibrationError::TimedOut { .. })) = result else {
            panic!("expected a time-out, got {result:?}");
        };
        assert!(
            e.to_string()
                .contains("take one with `hrc-station background`"),
            "{e}"
        );
    }

    /// An orange room, not skin even unbalanced: the second look finds the pale palm, but
    /// without a reference its balanced sample holds no skin. Refused, and the message
    /// says why and to take a reference first.
    #[test]
    fn a_palm_seen_only_unbalanced_without_a_reference_is_refused_with_what_to_do() {
        let (spec, _) = pale_palm_in(Rgb::new(230, 120, 20));
        let mut source = Scenes::new(spec.clone(), vec![Some(spec)]);
        let (result, r) = run(&mut source, &PalmOptions::default());
        let Err(
            e @ StationError::Calibration(CalibrationError::TimedOut {
                refused_unbalanced, ..
            }),
        ) = result
        else {
            panic!("expected a time-out, got {result:?}");
        };
        assert!(refused_unbalanced > 0, "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains("seen only with the white balance off"),
            "{msg}"
        );
        assert!(msg.contains("hrc-station background"), "{msg}");
        assert_eq!(r.calibration(), None);
    }

    /// A pale operator's open palm before a plain `wall`, and the empty room.
    fn pale_palm_in(wall: Rgb) -> (SceneSpec, Vec<u8>) {
        use hrc_core::synth::{render_background, Clutter};
        let mut spec = palm(42, Some(Rgb::new(241, 217, 188)));
        spec.clutter = Clutter::plain(wall);
        let mut room = Vec::new();
        render_background(&spec, &mut room);
        (spec, room)
    }
}
