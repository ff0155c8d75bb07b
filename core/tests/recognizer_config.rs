//! Any recogniser configuration a user can write is either refused by
//! `RecognizerConfig::validate`, naming the field, or read without a panic or an overflow:
//! arbitrary values for every numeric field (0, the type's extremes, NaN, infinities,
//! negatives) on a few synthetic frames, plain, against a reference of the empty room, with
//! a skin calibration and at another frame size. Run it in a debug build too (overflow
//! checks on): `cargo test -p hrc-core --test recognizer_config`.
//!
//! The learned stage's fields are validated but not run here (that needs a landmark model).

use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::pose::Pose;
use hrc_core::recognizer::{ConfigError, Recognizer, RecognizerConfig};
use hrc_core::synth::{render, render_background, Difficulty, SceneSpec};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use std::collections::BTreeSet;

/// Where a numeric field lives.
#[derive(Clone, Copy)]
enum Slot {
    F32(fn(&mut RecognizerConfig) -> &mut f32),
    U8(fn(&mut RecognizerConfig) -> &mut u8),
    I16(fn(&mut RecognizerConfig) -> &mut i16),
    U16(fn(&mut RecognizerConfig) -> &mut u16),
    U32(fn(&mut RecognizerConfig) -> &mut u32),
    Usize(fn(&mut RecognizerConfig) -> &mut usize),
}

macro_rules! slots {
    ($($kind:ident $($f:ident).+),* $(,)?) => {
        &[$((
            concat!($(stringify!($f), "."),+),
            Slot::$kind(|c: &mut RecognizerConfig| &mut c.$($f).+),
        )),*]
    };
}

/// Every numeric field, by the dotted name `validate` uses (with a trailing dot the
/// macro leaves, cut off in [`name`]).
const FIELDS: &[(&str, Slot)] = slots![
    U32 work_width,
    U32 work_height,
    F32 wb_top_fraction,
    F32 wb_max_gain,
    F32 skin_prior.mean_cb,
    F32 skin_prior.mean_cr,
    F32 skin_prior.var_cb,
    F32 skin_prior.var_cr,
    F32 skin_prior.cov,
    F32 skin_max_d2,
    U8 skin_min_score,
    U8 min_cr_excess,
    I16 min_cr_minus_cb,
    U8 majority,
    U8 luma_min,
    U8 luma_max,
    F32 adapt_max_d2,
    F32 adapt_min_var,
    F32 min_region_fraction,
    U32 min_hand_area_px,
    Usize max_candidates,
    F32 shape.solidity.min,
    F32 shape.solidity.max,
    F32 shape.solidity.tolerance,
    F32 shape.circularity.min,
    F32 shape.circularity.max,
    F32 shape.circularity.tolerance,
    F32 shape.extent.min,
    F32 shape.extent.max,
    F32 shape.extent.tolerance,
    F32 shape_weight,
    F32 size_weight,
    F32 convex_solidity,
    F32 min_hand_score,
    F32 palm_circle_ratio,
    F32 palm_exit_ratio,
    F32 palm_reach_ratio,
    F32 palm_plateau,
    F32 finger_min_length_ratio,
    F32 finger_max_length_ratio,
    F32 palm_tip_reach_ratio,
    F32 palm_tip_min_depth,
    F32 finger_min_tip_ratio,
    F32 spread_thumb.max_base_drop_ratio,
    F32 spread_thumb.max_width_ratio,
    F32 spread_thumb.min_length_ratio,
    F32 spread_thumb.max_angle_deg,
    U32 other_palms.max_tried,
    F32 other_palms.min_depth_ratio,
    F32 short_thumb.min_length_ratio,
    F32 short_thumb.min_angle_deg,
    F32 short_thumb.max_angle_deg,
    F32 short_thumb.min_base_ratio,
    F32 short_thumb.max_width_ratio,
    F32 apart_thumb.max_length_ratio,
    F32 apart_thumb.min_gap_ratio,
    F32 finger_min_width_ratio,
    F32 finger_max_border_ratio,
    F32 finger_width_ratio,
    F32 finger_crack_max_span_ratio,
    F32 finger_pair_min_run_ratio,
    F32 finger_pair_max_run_ratio,
    F32 finger_valley_contrast,
    F32 forearm_min_width_ratio,
    F32 forearm_stub_min_base_ratio,
    F32 forearm_stub_max_tilt_deg,
    F32 thumb_min_angle_deg,
    F32 thumb_min_gap_deg,
    F32 thumb_max_base_ratio,
    F32 single_thumb_max_length_ratio,
    F32 single_thumb_min_angle_deg,
    F32 single_thumb_max_tip_ratio,
    F32 decision.two_thumb_deg,
    F32 decision.two_no_thumb_deg,
    F32 decision.three_thumb_deg,
    F32 decision.three_no_thumb_deg,
    F32 decision.four_thumb_deg,
    U16 background.min_difference,
    F32 background.max_changed_fraction,
    F32 calibrated_gate_sd,
    F32 calibrated_colour_weight,
    F32 calibrated_colour_max_d2,
    F32 closer_look.max_palm_px,
    F32 closer_look.palm_px,
    F32 closer_look.margin_ratio,
    U32 landmarks.work_width,
    U32 landmarks.work_height,
    Usize landmarks.max_candidates,
    F32 landmarks.box_margin,
    Usize landmarks.refine,
    F32 landmarks.refine_scale,
    Usize landmarks.polish,
    F32 landmarks.extra_margin,
    F32 landmarks.min_presence,
    F32 landmarks.stop_presence,
    Usize landmarks.fallback_grid,
    F32 landmarks.fallback_window,
    F32 landmarks.rules.finger_max_bend_deg,
    F32 landmarks.rules.finger_reach_ratio,
    F32 landmarks.rules.finger_min_thumb_gap,
    F32 landmarks.rules.thumb_max_bend_deg,
    F32 landmarks.rules.thumb_min_index_gap,
    F32 landmarks.rules.thumb_min_tip_gap,
];

fn name(field: &(&'static str, Slot)) -> &'static str {
    field.0.trim_end_matches('.')
}

fn slot(field: &str) -> Option<Slot> {
    FIELDS.iter().find(|f| name(f) == field).map(|f| f.1)
}

/// One field's draw: kept at its default, or set from the float or the integer (cast to
/// the field's type, wrapping: every bit pattern of the narrower types is reached).
#[derive(Debug, Clone, Copy)]
struct Draw {
    set: bool,
    float: f32,
    int: u64,
    /// Which end of its range a refused value is moved to when the config is repaired.
    to_max: bool,
}

fn special_floats() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(0.0f32),
        Just(-0.0),
        Just(1.0),
        Just(-1.0),
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(f32::MAX),
        Just(f32::MIN),
        Just(f32::MIN_POSITIVE),
        Just(1e-30),
        Just(0.5),
        Just(16.0),
        Just(180.0),
        Just(255.0),
        Just(65025.0),
        Just(1e9),
    ]
}

fn special_ints() -> impl Strategy<Value = u64> {
    prop_oneof![
        Just(0u64),
        Just(1),
        Just(9),
        Just(10),
        Just(16),
        Just(17),
        Just(64),
        Just(255),
        Just(256),
        Just(765),
        Just(766),
        Just(4096),
        Just(32768),
        Just(u64::from(u32::MAX)),
        Just(u64::MAX),
    ]
}

fn draw() -> impl Strategy<Value = Draw> {
    let float = prop_oneof![
        2 => special_floats(),
        1 => proptest::num::f32::ANY,
        2 => -300.0f32..300.0,
    ];
    let int = prop_oneof![2 => special_ints(), 1 => any::<u64>(), 2 => 0u64..1000];
    // Most fields keep their default, so a fair share of configs is valid as drawn.
    (prop::bool::weighted(0.12), float, int, any::<bool>()).prop_map(|(set, float, int, to_max)| {
        Draw {
            set,
            float,
            int,
            to_max,
        }
    })
}

fn apply(c: &mut RecognizerConfig, s: Slot, d: &Draw) {
    match s {
        Slot::F32(f) => *f(c) = d.float,
        Slot::U8(f) => *f(c) = d.int as u8,
        Slot::I16(f) => *f(c) = d.int as i16,
        Slot::U16(f) => *f(c) = d.int as u16,
        Slot::U32(f) => *f(c) = d.int as u32,
        Slot::Usize(f) => *f(c) = d.int as usize,
    }
}

/// Sets an integer field to `v` (an end of its range, so it fits the field's type).
fn set_int(c: &mut RecognizerConfig, s: Slot, v: i128) -> Result<(), TestCaseError> {
    let bad = || TestCaseError::fail(format!("range end {v} does not fit its field"));
    match s {
        Slot::U8(f) => *f(c) = u8::try_from(v).map_err(|_| bad())?,
        Slot::I16(f) => *f(c) = i16::try_from(v).map_err(|_| bad())?,
        Slot::U16(f) => *f(c) = u16::try_from(v).map_err(|_| bad())?,
        Slot::U32(f) => *f(c) = u32::try_from(v).map_err(|_| bad())?,
        Slot::Usize(f) => *f(c) = usize::try_from(v).map_err(|_| bad())?,
        Slot::F32(_) => return Err(TestCaseError::fail("an integer range on a float field")),
    }
    Ok(())
}

/// Moves the field `e` names to the end of the range `e` gives (or swaps a reversed pair,
/// or restores the prior), so that a refused config becomes one at its ranges' edges.
fn repair(c: &mut RecognizerConfig, e: &ConfigError, draws: &[Draw]) -> Result<(), TestCaseError> {
    let unknown = |f: &str| TestCaseError::fail(format!("validate names {f:?}, not a field"));
    let to_max = |f: &str| {
        FIELDS
            .iter()
            .position(|x| name(x) == f)
            .is_some_and(|i| draws[i].to_max)
    };
    match *e {
        ConfigError::NotFinite {
            field, min, max, ..
        }
        | ConfigError::OutOfRange {
            field, min, max, ..
        } => match slot(field) {
            Some(Slot::F32(f)) => *f(c) = if to_max(field) { max } else { min },
            _ => return Err(unknown(field)),
        },
        ConfigError::IntegerOutOfRange {
            field, min, max, ..
        } => {
            let s = slot(field).ok_or_else(|| unknown(field))?;
            set_int(c, s, if to_max(field) { max } else { min })?;
        }
        ConfigError::Reversed {
            low_field,
            high_field,
            ..
        } => match (slot(low_field), slot(high_field)) {
            (Some(Slot::F32(lo)), Some(Slot::F32(hi))) => {
                let (a, b) = (*lo(c), *hi(c));
                (*lo(c), *hi(c)) = (b, a);
            }
            (Some(Slot::U8(lo)), Some(Slot::U8(hi))) => {
                let (a, b) = (*lo(c), *hi(c));
                (*lo(c), *hi(c)) = (b, a);
            }
            _ => return Err(unknown(low_field)),
        },
        ConfigError::SkinPrior { .. } => {
            c.skin_prior = RecognizerConfig::default().skin_prior;
        }
        ref other => return Err(TestCaseError::fail(format!("unexpected {other:?}"))),
    }
    Ok(())
}

/// Reads a few synthetic frames every way the recogniser can be used.
fn read_frames(config: RecognizerConfig, seed: u64) -> Result<(), TestCaseError> {
    let mut rec = Recognizer::new(config).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let (w, h) = (96, 72);
    let pose = Pose::ALL[(seed % Pose::ALL.len() as u64) as usize];
    let spec = SceneSpec::sample(seed, Some(pose), w, h, Difficulty::Typical);
    let (mut frame, mut room) = (Vec::new(), Vec::new());
    let truth = render(&spec, &mut frame);
    render_background(&spec, &mut room);
    let view = ImageView::packed(&frame, w, h, PixelFormat::Rgb8).unwrap();
    let empty = ImageView::packed(&room, w, h, PixelFormat::Rgb8).unwrap();
    let sane = |rec: &mut Recognizer, v: &ImageView<'_>| {
        let obs = rec.process(v);
        prop_assert_eq!((obs.width, obs.height), (v.width(), v.height()));
        prop_assert!(
            (0.0..=1.0).contains(&obs.confidence),
            "confidence {}",
            obs.confidence
        );
        prop_assert!(obs.mask.gains.iter().all(|g| g.is_finite()));
        Ok(())
    };
    sane(&mut rec, &view)?;
    // Calibrated on the palm (as the page's box), then the whole frame (walls included).
    let ((cx, cy), r) = (truth.palm_centre, truth.palm_radius * 0.6);
    // (`as` saturates; `calibrate` clips a box that leaves the frame.)
    let px = |v: f32| v as u32;
    rec.calibrate(&view, [px(cx - r), px(cy - r), px(cx + r), px(cy + r)]);
    sane(&mut rec, &view)?;
    rec.calibrate(&view, [0, 0, u32::MAX, u32::MAX]);
    rec.set_background(&empty);
    sane(&mut rec, &view)?;
    sane(&mut rec, &empty)?;
    rec.clear_calibration();
    sane(&mut rec, &view)?;
    // Another frame size: the reference does not apply.
    let (sw, sh) = (64, 48);
    let small = SceneSpec::sample(seed ^ 1, Some(pose), sw, sh, Difficulty::Clean);
    render(&small, &mut frame);
    sane(
        &mut rec,
        &ImageView::packed(&frame, sw, sh, PixelFormat::Rgb8).unwrap(),
    )?;
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    /// A drawn config is refused or read; refused, it is moved field by field to the ends
    /// of the ranges the errors name until it is accepted, and then read too.
    #[test]
    fn any_config_is_refused_or_read_without_a_panic(
        draws in prop::collection::vec(draw(), FIELDS.len()),
        seed in 0u64..1_000_000,
    ) {
        let mut c = RecognizerConfig::default();
        for (f, d) in FIELDS.iter().zip(&draws) {
            if d.set {
                apply(&mut c, f.1, d);
            }
        }
        match c.validate() {
            Ok(()) => read_frames(c, seed)?,
            Err(e) => {
                prop_assert!(Recognizer::new(c).is_err());
                // The first problem is the first of the list, and names a real field.
                // (Compared as text: a NaN value is not equal to itself.)
                let first = c.problems().first().map(ToString::to_string);
                prop_assert_eq!(first, Some(e.to_string()));
                let mut repaired = c;
                let mut steps = 0;
                while let Err(e) = repaired.validate() {
                    repair(&mut repaired, &e, &draws)?;
                    steps += 1;
                    prop_assert!(steps <= 2 * FIELDS.len(), "repair does not converge: {e}");
                }
                read_frames(repaired, seed)?;
            }
        }
    }

    /// Each field alone set to anything: refused (naming that field) or read.
    #[test]
    fn one_field_at_any_value_is_refused_by_name_or_read(
        which in 0..FIELDS.len(),
        d in draw(),
        seed in 0u64..1_000_000,
    ) {
        let field = &FIELDS[which];
        let mut c = RecognizerConfig::default();
        apply(&mut c, field.1, &d);
        match c.validate() {
            Ok(()) => read_frames(c, seed)?,
            Err(e) => {
                let n = name(field);
                // A prior field is reported as the prior; a reversed pair by its lower end.
                let expected = if n.starts_with("skin_prior.") { "skin_prior" } else { n };
                let other_end = match e {
                    ConfigError::Reversed { high_field, .. } => high_field == n,
                    _ => false,
                };
                prop_assert!(e.field() == expected || other_end, "{n}: {e}");
            }
        }
    }
}

/// The table above is every numeric field: a field added to the config and not here fails.
#[test]
fn the_table_holds_every_numeric_field() {
    fn leaves(v: &serde_json::Value, path: &str, out: &mut BTreeSet<String>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, v) in m {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    leaves(v, &p, out);
                }
            }
            serde_json::Value::Number(_) => {
                out.insert(path.to_owned());
            }
            _ => {}
        }
    }
    let mut json = BTreeSet::new();
    leaves(
        &serde_json::to_value(RecognizerConfig::default()).unwrap(),
        "",
        &mut json,
    );
    let table: BTreeSet<String> = FIELDS.iter().map(|f| name(f).to_owned()).collect();
    assert_eq!(table.len(), FIELDS.len(), "a field is listed twice");
    assert_eq!(json, table);
}

/// Out of range for every integer field once cast: 255 as u8, 32767 as i16 and u16, and
/// beyond 2³¹ as u32 and usize.
const TOO_LARGE: u64 = 0x7fff_ffff_ffff_7fff;

/// The fields whose every value is usable (the u8 gates; the luma pair only as a pair).
const UNCHECKED: [&str; 4] = ["skin_min_score", "min_cr_excess", "luma_min", "luma_max"];

/// Every other field is checked: NaN (floats) or [`TOO_LARGE`] (integers) is refused
/// by that field's name, so a field added without a range fails here.
#[test]
fn every_field_with_a_range_is_checked() {
    for f in FIELDS {
        let mut c = RecognizerConfig::default();
        let extreme = Draw {
            set: true,
            float: f32::NAN,
            int: TOO_LARGE,
            to_max: true,
        };
        apply(&mut c, f.1, &extreme);
        let n = name(f);
        match c.validate() {
            Ok(()) => assert!(UNCHECKED.contains(&n), "{n} accepts {extreme:?}"),
            Err(e) => {
                let expected = if n.starts_with("skin_prior.") {
                    "skin_prior"
                } else {
                    n
                };
                assert_eq!(e.field(), expected);
                // An unchecked field is refused only as the lower end of a reversed pair.
                let reversed = matches!(e, ConfigError::Reversed { .. });
                assert!(!UNCHECKED.contains(&n) || reversed, "{n}: {e}");
            }
        }
    }
}

/// Every range end `validate` names is accepted, for every field at once at its low ends
/// and at once at its high ends.
#[test]
fn every_field_at_either_end_of_its_range_is_read() {
    for to_max in [false, true] {
        let mut c = RecognizerConfig::default();
        let draws = vec![
            Draw {
                set: true,
                float: f32::NAN,
                int: TOO_LARGE,
                to_max,
            };
            FIELDS.len()
        ];
        // Out of range first (NaN, TOO_LARGE), then moved to the named end.
        for (f, d) in FIELDS.iter().zip(&draws) {
            if !name(f).starts_with("skin_prior.") {
                apply(&mut c, f.1, d);
            }
        }
        let mut steps = 0;
        while let Err(e) = c.validate() {
            repair(&mut c, &e, &draws).unwrap();
            steps += 1;
            assert!(steps <= 2 * FIELDS.len(), "{e}");
        }
        // Everything with a range was refused and moved (not the prior, left out above,
        // nor the unchecked u8 gates).
        assert_eq!(steps, FIELDS.len() - 5 - UNCHECKED.len());
        for seed in 0..4 {
            read_frames(c, seed).unwrap();
        }
    }
}
