use super::*;
use crate::image::{ImageView, PixelFormat};
use crate::pose::Pose;
use alloc::vec;
use alloc::vec::Vec;
use proptest::prelude::*;

const SKIN: [u8; 3] = [214, 160, 130];
const WALL: [u8; 3] = [70, 90, 120];

/// A crude open hand: palm disc, five finger bars fanned around it, a forearm below.
fn drawn_hand(w: usize, h: usize, fingers: &[f32]) -> Vec<u8> {
    let full: Vec<(f32, f32)> = fingers.iter().map(|&deg| (deg, 2.6)).collect();
    drawn_hand_of(w, h, &full)
}

/// [`drawn_hand`] with each finger's (angle, reach from the palm centre × palm radius).
fn drawn_hand_of(w: usize, h: usize, fingers: &[(f32, f32)]) -> Vec<u8> {
    let mut px = vec![0u8; w * h * 3];
    let (cx, cy, r) = (w as f32 * 0.5, h as f32 * 0.55, h as f32 * 0.12);
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f32 - cx, y as f32 - cy);
            let mut on = fx * fx + fy * fy <= r * r || (fy > 0.0 && fx.abs() < r * 0.8);
            for &(deg, reach) in fingers {
                let a = deg.to_radians();
                let (ux, uy) = (a.sin(), -a.cos());
                let along = fx * ux + fy * uy;
                let across = (fx * uy - fy * ux).abs();
                on |= along > 0.0 && along < r * reach && across < r * 0.2;
            }
            let c = if on { SKIN } else { WALL };
            px[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&c);
        }
    }
    px
}

/// A 320 × 240 frame read with `config`.
fn run_with(px: &[u8], config: RecognizerConfig) -> Observation {
    let mut r = Recognizer::new(config).unwrap();
    let v = ImageView::packed(px, 320, 240, PixelFormat::Rgb8).unwrap();
    r.process(&v).clone()
}

fn run(px: &[u8], w: u32, h: u32) -> Observation {
    let mut r = Recognizer::default();
    let v = ImageView::packed(px, w, h, PixelFormat::Rgb8).unwrap();
    r.process(&v).clone()
}

#[test]
fn reads_a_drawn_open_hand_as_five() {
    let px = drawn_hand(320, 240, &[-80.0, -30.0, -10.0, 10.0, 30.0]);
    let o = run(&px, 320, 240);
    let hand = o.hand.as_ref().expect("a hand");
    assert_eq!(hand.finger_count(), 5, "{:?}", hand.segments);
    assert!(hand.forearm);
    assert_eq!(o.pose, Some(Pose::M5));
    assert!(hand.segments[0].thumb);
}

/// A lone segment whose tip clears the fist by little is a thumbs-up even when it stands
/// nearly upright; one a finger's length above the palm is a raised index.
#[test]
fn a_short_upright_lone_segment_is_a_thumbs_up_and_a_long_one_an_index() {
    let thumb = run(&drawn_hand_of(320, 240, &[(10.0, 2.0)]), 320, 240);
    let hand = thumb.hand.as_ref().expect("a hand");
    assert_eq!(hand.finger_count(), 1, "{:?}", hand.segments);
    let lean = hand.segments[0].angle_deg.abs();
    assert!(
        lean < Recognizer::default().config().single_thumb_min_angle_deg,
        "{lean}"
    );
    assert_eq!(thumb.pose, Some(Pose::RA), "{:?}", hand.segments);
    let index = run(&drawn_hand_of(320, 240, &[(5.0, 2.6)]), 320, 240);
    assert_eq!(index.pose, Some(Pose::M1), "{:?}", index.hand);
}

#[test]
fn reads_spread_and_close_pairs_on_the_right_side_of_the_threshold() {
    // Index and middle close together: 2; index and little spread: RC.
    let o = run(&drawn_hand(320, 240, &[-10.0, 12.0]), 320, 240);
    assert_eq!(
        o.pose,
        Some(Pose::M2),
        "{:?}",
        o.hand.map(|h| h.theta_max_deg)
    );
    let o = run(&drawn_hand(320, 240, &[-27.0, 33.0]), 320, 240);
    assert_eq!(
        o.pose,
        Some(Pose::RC),
        "{:?}",
        o.hand.map(|h| h.theta_max_deg)
    );
}

#[test]
fn degenerate_frames_give_no_hand_not_a_panic() {
    for (w, h) in [(1u32, 1u32), (2, 1), (1, 500), (640, 480)] {
        for fill in [[0u8; 3], SKIN, [255; 3]] {
            let px: Vec<u8> = core::iter::repeat_n(fill, (w * h) as usize)
                .flatten()
                .collect();
            let o = run(&px, w, h);
            assert!(o.pose.is_none() || o.hand.is_some());
        }
    }
    let black = run(&vec![0u8; 64 * 48 * 3], 64, 48);
    assert_eq!(black.no_pose, Some(NoPose::NoSkin));
}

#[test]
fn same_frame_same_observation_and_formats_agree() {
    let px = drawn_hand(160, 120, &[-70.0, -5.0, 15.0]);
    let mut r = Recognizer::default();
    let v = ImageView::packed(&px, 160, 120, PixelFormat::Rgb8).unwrap();
    let a = r.process(&v).clone();
    let b = r.process(&v).clone();
    assert_eq!(a, b);
    let rgba: Vec<u8> = px.chunks(3).flat_map(|p| [p[0], p[1], p[2], 255]).collect();
    let v = ImageView::packed(&rgba, 160, 120, PixelFormat::Rgba8).unwrap();
    assert_eq!(r.process(&v).clone(), a);
}

#[test]
fn calibration_takes_the_sampled_colour() {
    let px = drawn_hand(160, 120, &[0.0]);
    let mut r = Recognizer::default();
    let v = ImageView::packed(&px, 160, 120, PixelFormat::Rgb8).unwrap();
    let g = r
        .calibrate(&v, [70, 60, 90, 80])
        .expect("palm pixels are skin");
    assert!((g.mean_cr - 150.0).abs() < 20.0, "{g:?}");
    assert_eq!(r.base_skin_model(), g);
    // A region of wall holds no skin: the calibration is refused and kept.
    assert!(r.calibrate(&v, [0, 0, 10, 10]).is_none());
    assert_eq!(r.base_skin_model(), g);
}

/// Extreme gate settings from a config file never overflow: the largest Cr excess gates
/// everything out, in calibration and in reading, against a reference too.
#[test]
fn the_largest_cr_excess_is_safe_everywhere() {
    let px = drawn_hand(160, 120, &[0.0]);
    let v = ImageView::packed(&px, 160, 120, PixelFormat::Rgb8).unwrap();
    let mut r = Recognizer::new(RecognizerConfig {
        min_cr_excess: u8::MAX,
        ..RecognizerConfig::default()
    })
    .unwrap();
    assert!(r.calibrate(&v, [0, 0, 159, 119]).is_none());
    r.set_background(&v);
    assert_eq!(r.process(&v).no_pose, Some(NoPose::NoSkin));
}

/// `px` in a light room with a skin-coloured door: the wall repainted light grey, and a
/// door from column `x0` to the right edge, full height.
fn with_door(mut px: Vec<u8>, w: usize, h: usize, x0: usize) -> Vec<u8> {
    const LIGHT: [u8; 3] = [190, 190, 186];
    const DOOR: [u8; 3] = [178, 128, 98];
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) * 3;
            if px[i..i + 3] == WALL {
                px[i..i + 3].copy_from_slice(if x >= x0 { &DOOR } else { &LIGHT });
            }
        }
    }
    px
}

/// A hand against a skin-coloured door merges with it into one region; with a reference
/// frame of the empty room the door is no longer skin and the hand reads right.
#[test]
fn a_reference_of_the_empty_room_keeps_a_skin_coloured_door_out_of_the_hand() {
    let (w, h) = (320usize, 240usize);
    let scene = with_door(
        drawn_hand(w, h, &[-40.0, -15.0, 5.0, 25.0, 55.0]),
        w,
        h,
        212,
    );
    let room = with_door(WALL.repeat(w * h), w, h, 212);
    fn view(px: &[u8]) -> ImageView<'_> {
        ImageView::packed(px, 320, 240, PixelFormat::Rgb8).unwrap()
    }
    let mut r = Recognizer::default();
    let merged = r.process(&view(&scene)).clone();
    assert_ne!(
        merged.pose,
        Some(Pose::M5),
        "the door should spoil the plain reading"
    );
    r.set_background(&view(&room));
    assert!(r.has_background());
    let o = r.process(&view(&scene)).clone();
    assert_eq!(o.mask.background, BackgroundUse::Used);
    assert!(o.mask.changed_fraction > 0.02 && o.mask.changed_fraction < 0.3);
    assert_eq!(o.pose, Some(Pose::M5), "{:?}", o.no_pose);
    let hand = o.hand.expect("a hand");
    // The little finger reaches to x ≈ 226 over the door; the door goes on to 319.
    assert!(
        hand.bbox[2] < 235,
        "the box {:?} takes in the door",
        hand.bbox
    );
    // Forgetting the reference gives the plain reading back.
    r.clear_background();
    assert_eq!(r.process(&view(&scene)).clone(), merged);
}

/// An operator close to the camera changes most of the frame (their shirt fills its sides)
/// and the reference still holds for the rest: it is used, and the skin-coloured door stays
/// out of the hand. At the old limit (60 % changed) the frame lost its reference.
#[test]
fn a_person_filling_most_of_the_frame_keeps_the_reference() {
    let (w, h) = (320usize, 240usize);
    let room = with_door(WALL.repeat(w * h), w, h, 212);
    let mut scene = with_door(
        drawn_hand(w, h, &[-40.0, -15.0, 5.0, 25.0, 55.0]),
        w,
        h,
        212,
    );
    const SHIRT: [u8; 3] = [40, 60, 120];
    for y in 0..h {
        for x in (0..96).chain(236..w) {
            scene[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&SHIRT);
        }
    }
    fn view(px: &[u8]) -> ImageView<'_> {
        ImageView::packed(px, 320, 240, PixelFormat::Rgb8).unwrap()
    }
    let mut r = Recognizer::default();
    r.set_background(&view(&room));
    let o = r.process(&view(&scene)).clone();
    assert!(o.mask.changed_fraction > 0.6, "{}", o.mask.changed_fraction);
    assert_eq!(o.mask.background, BackgroundUse::Used);
    assert_eq!(o.pose, Some(Pose::M5), "{:?}", o.no_pose);
    let mut old = RecognizerConfig::default();
    old.background.max_changed_fraction = 0.6;
    let mut r = Recognizer::new(old).unwrap();
    r.set_background(&view(&room));
    assert_eq!(
        r.process(&view(&scene)).mask.background,
        BackgroundUse::Stale
    );
}

/// A reference that no longer matches (most of the frame changed), or was taken at another
/// size, is not used: the reading is the plain one, and the observation says why.
#[test]
fn a_stale_or_other_sized_reference_is_ignored() {
    let (w, h) = (160usize, 120usize);
    let scene = drawn_hand(w, h, &[-27.0, 33.0]);
    fn view(px: &[u8], w: usize, h: usize) -> ImageView<'_> {
        ImageView::packed(px, w as u32, h as u32, PixelFormat::Rgb8).unwrap()
    }
    let mut r = Recognizer::default();
    let plain = r.process(&view(&scene, w, h)).clone();
    assert_eq!(plain.mask.background, BackgroundUse::None);
    let white = vec![255u8; w * h * 3];
    r.set_background(&view(&white, w, h));
    let o = r.process(&view(&scene, w, h)).clone();
    assert_eq!(o.mask.background, BackgroundUse::Stale);
    assert_eq!(o.pose, plain.pose);
    assert_eq!(o.candidates, plain.candidates);
    let small = vec![0u8; 80 * 60 * 3];
    r.set_background(&view(&small, 80, 60));
    let o = r.process(&view(&scene, w, h)).clone();
    assert_eq!(o.mask.background, BackgroundUse::OtherSize);
    assert_eq!(o.candidates, plain.candidates);
}

/// An open hand of `skin` on a grey wall, and the wall alone.
fn open_hand_on_grey(w: usize, h: usize, skin: [u8; 3]) -> (Vec<u8>, Vec<u8>) {
    let mut px = drawn_hand(w, h, &[-60.0, -20.0, 0.0, 20.0, 40.0]);
    for p in px.chunks_exact_mut(3) {
        let c = if p == SKIN { skin } else { [128; 3] };
        p.copy_from_slice(&c);
    }
    (px, vec![128u8; w * h * 3])
}

/// A pale hand under cool light is nearly neutral: the fixed Cr gates (there to keep
/// walls out) drop it, even calibrated; with a reference of the empty scene keeping the
/// walls out, the gates follow the operator's own skin.
#[test]
fn calibrating_on_a_pale_palm_lowers_the_gates_to_it_against_a_reference() {
    let (w, h) = (320usize, 240usize);
    // Cr about 132 after white balance: between half the fixed Cr gate (131), which the
    // calibration samples above, and the fixed gate (134).
    const PALE: [u8; 3] = [203, 192, 185];
    let (px, grey) = open_hand_on_grey(w, h, PALE);
    let v = ImageView::packed(&px, w as u32, h as u32, PixelFormat::Rgb8).unwrap();
    let mut r = Recognizer::default();
    let plain = r.process(&v).clone();
    assert_ne!(plain.pose, Some(Pose::M5), "{:?}", plain.mask);
    // The palm: the drawn hand's disc is at (160, 132) with radius 28.8.
    let g = r
        .calibrate(&v, [145, 118, 175, 146])
        .expect("the palm is sampled");
    assert!(
        g.mean_cr < 128.0 + f32::from(r.config().min_cr_excess),
        "{g:?}"
    );
    assert_ne!(
        r.process(&v).pose,
        Some(Pose::M5),
        "calibrated, no reference"
    );
    r.set_background(&ImageView::packed(&grey, w as u32, h as u32, PixelFormat::Rgb8).unwrap());
    let o = r.process(&v).clone();
    assert_eq!(o.pose, Some(Pose::M5), "{:?} {:?}", o.mask, o.no_pose);
}

/// A pale hand in a warm room comes out of white balance cyan (Cr below neutral): no
/// warm pixel to calibrate on and none to read. Against a reference of the empty scene the
/// palm is what changed, whatever its colour, and the gates follow it below neutral.
#[test]
fn a_palm_white_balance_turns_cyan_calibrates_and_reads_against_a_reference() {
    let (w, h) = (320usize, 240usize);
    // Cr ≈ 117, Cr − Cb ≈ −19 on a grey wall (gains ≈ 1).
    const CYAN: [u8; 3] = [170, 190, 200];
    let (px, grey) = open_hand_on_grey(w, h, CYAN);
    let v = ImageView::packed(&px, w as u32, h as u32, PixelFormat::Rgb8).unwrap();
    let palm = [145, 118, 175, 146];
    let mut r = Recognizer::default();
    assert_eq!(r.calibrate(&v, palm), None, "nothing warm to sample");
    assert_eq!(r.process(&v).hand, None);
    r.set_background(&ImageView::packed(&grey, w as u32, h as u32, PixelFormat::Rgb8).unwrap());
    let g = r.calibrate(&v, palm).expect("the changed palm is sampled");
    assert!(g.mean_cr < 128.0, "{g:?}");
    let o = r.process(&v).clone();
    assert_eq!(o.pose, Some(Pose::M5), "{:?} {:?}", o.mask, o.no_pose);
    // Without the reference the calibrated gates go back up to the fixed ones.
    r.clear_background();
    assert_ne!(r.process(&v).pose, Some(Pose::M5));
}

fn finite(o: &Observation) -> bool {
    let ok = |v: f32| v.is_finite();
    o.candidates
        .iter()
        .all(|c| ok(c.solidity) && ok(c.circularity) && ok(c.extent) && ok(c.score))
        && o.hand.as_ref().is_none_or(|h| {
            ok(h.palm_radius)
                && ok(h.theta_max_deg)
                && h.segments
                    .iter()
                    .all(|s| ok(s.angle_deg) && ok(s.tip[0]) && ok(s.tip[1]))
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Noise, blocks of skin and odd sizes never panic, and every output is finite and in
    /// the frame.
    #[test]
    fn arbitrary_frames_are_safe(w in 1u32..96, h in 1u32..96, seed in any::<u64>(), blocks in 0usize..6, reference in any::<bool>()) {
        let mut s = seed | 1;
        let mut next = move || { s ^= s << 13; s ^= s >> 7; s ^= s << 17; s };
        let mut px: Vec<u8> = (0..w * h * 3).map(|_| next() as u8).collect();
        for _ in 0..blocks {
            let (x0, y0) = ((next() % u64::from(w)) as u32, (next() % u64::from(h)) as u32);
            let (bw, bh) = ((next() % 40) as u32, (next() % 40) as u32);
            for y in y0..(y0 + bh).min(h) { for x in x0..(x0 + bw).min(w) {
                let i = ((y * w + x) * 3) as usize;
                px[i..i + 3].copy_from_slice(&SKIN);
            }}
        }
        let o = if reference {
            // Against a reference of noise of its own (another exposure of nothing alike).
            let bg: Vec<u8> = (0..w * h * 3).map(|_| next() as u8).collect();
            let mut r = Recognizer::default();
            r.set_background(&ImageView::packed(&bg, w, h, PixelFormat::Rgb8).unwrap());
            r.process(&ImageView::packed(&px, w, h, PixelFormat::Rgb8).unwrap()).clone()
        } else {
            run(&px, w, h)
        };
        prop_assert!(finite(&o));
        if let Some(hand) = &o.hand {
            prop_assert!(hand.bbox[2] < w && hand.bbox[3] < h);
            prop_assert!(hand.segments.len() <= 6);
        }
        for c in &o.candidates {
            prop_assert!(c.bbox[0] <= c.bbox[2] && c.bbox[2] < w + o.scale);
        }
    }
}

#[test]
fn gained_ycc_tables_equal_ycbcr_of_the_gained_pixel() {
    use crate::image::skin::ycbcr;
    for gains in [[1.0, 1.0, 1.0], [1.37, 0.92, 2.5], [0.5, 3.0, 1.01]] {
        let convert = super::GainedYcc::new(gains);
        let g = gains.map(|v| (v * 256.0) as u32);
        let gain = |v: u8, c: usize| ((u32::from(v) * g[c]) >> 8).min(255) as u8;
        for r in (0..=255u8).step_by(5) {
            for gr in (0..=255u8).step_by(7) {
                for b in (0..=255u8).step_by(3) {
                    let want = ycbcr([gain(r, 0), gain(gr, 1), gain(b, 2)]);
                    assert_eq!(convert.apply([r, gr, b]), want, "{gains:?} {r} {gr} {b}");
                }
            }
        }
    }
}

proptest! {
    #[test]
    fn majority_filter_counts_the_three_by_three_neighbourhood(w in 1usize..20, h in 1usize..12, bits in proptest::collection::vec(0u8..2, 240), need in 0u8..10) {
        let src = Plane { width: w, height: h, data: bits[..w * h].to_vec() };
        let (mut dst, mut vsum) = (Plane::default(), Vec::new());
        let n = super::majority_filter(&src, &mut dst, &mut vsum, need);
        let at = |x: i64, y: i64| -> u8 {
            if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 { 0 } else { src.data[y as usize * w + x as usize] }
        };
        let mut count = 0;
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let around: u8 = (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (dx, dy))).map(|(dx, dy)| at(x + dx, y + dy)).sum();
                let want = if need <= 1 { at(x, y) } else { u8::from(at(x, y) != 0 && around >= need) };
                prop_assert_eq!(dst.data[y as usize * w + x as usize], want, "at ({}, {})", x, y);
                count += u32::from(want);
            }
        }
        prop_assert_eq!(n, count);
    }
}

/// A tilted hand whose arm the frame cuts inside the palm circle (so no forearm protrudes
/// from it) still takes its up direction from where it leaves the frame, not image up: a
/// thumb or a spread finger is judged against the hand's own axis.
#[test]
fn a_hand_cut_off_at_the_wrist_takes_its_axis_from_where_it_leaves_the_frame() {
    use crate::synth::{ground_truth, render, Difficulty, SceneSpec};
    for (seed, pose, tilt) in [
        (3, Pose::M7, 30.0f32),
        (4, Pose::RC, -30.0),
        (5, Pose::M5, 25.0),
    ] {
        let mut spec = SceneSpec::sample(seed, Some(pose), 320, 240, Difficulty::Clean);
        spec.tilt_deg = tilt;
        // Move the hand down until its wrist line's middle is 3 pixels above the bottom.
        let gt = ground_truth(&spec);
        let wrist_y = (gt.wrist[0].1 + gt.wrist[1].1) * 0.5;
        spec.centre.1 += 237.0 - wrist_y;
        let mut px = Vec::new();
        render(&spec, &mut px);
        let obs = run(&px, 320, 240);
        let hand = obs.hand.as_ref().expect("a hand");
        assert!(
            !hand.forearm,
            "seed {seed}: the arm should be cut inside the circle"
        );
        assert!(
            (hand.axis_deg - tilt).abs() < 12.0,
            "seed {seed}: axis {} for tilt {tilt}",
            hand.axis_deg
        );
        assert_eq!(obs.pose, Some(pose), "seed {seed}");
    }
}

/// The operator's thumbs-up (left) beside another person's open hand (right) a little
/// lighter than the operator: both are skin to the population prior and to the calibrated
/// model, and the open hand, with more fingers, has more evidence of being a hand. With a
/// calibration, colour is evidence too: the region nearest the operator's own tone wins.
#[test]
fn with_a_calibration_the_hand_of_the_operators_own_tone_is_chosen() {
    const OTHER: [u8; 3] = [230, 170, 150];
    let (hw, h) = (160usize, 240usize);
    let operator = drawn_hand_of(hw, h, &[(30.0, 2.0)]);
    let other = drawn_hand(hw, h, &[-60.0, -20.0, 0.0, 20.0, 40.0]);
    let w = 2 * hw;
    let mut px = vec![0u8; w * h * 3];
    for y in 0..h {
        for x in 0..hw {
            let at = (y * hw + x) * 3;
            let left = (y * w + x) * 3;
            px[left..left + 3].copy_from_slice(&operator[at..at + 3]);
            let mut c = [other[at], other[at + 1], other[at + 2]];
            if c == SKIN {
                c = OTHER;
            }
            px[left + hw * 3..left + hw * 3 + 3].copy_from_slice(&c);
        }
    }
    let v = ImageView::packed(&px, w as u32, h as u32, PixelFormat::Rgb8).unwrap();
    let mut r = Recognizer::default();
    let plain = r.process(&v).clone();
    assert_eq!(plain.pose, Some(Pose::M5), "{:?}", plain.candidates);
    // The operator's palm disc is at (80, 132) with radius 28.8.
    r.calibrate(&v, [65, 118, 95, 146])
        .expect("the palm is sampled");
    let o = r.process(&v).clone();
    assert_eq!(o.pose, Some(Pose::RA), "{:?}", o.candidates);
    let d2 = |c: &Candidate| c.colour_d2.expect("measured with a calibration");
    let chosen = o
        .candidates
        .iter()
        .find(|c| c.verdict == Verdict::Chosen)
        .unwrap();
    assert!(o
        .candidates
        .iter()
        .filter(|c| c.verdict == Verdict::Dropped)
        .all(|c| d2(c) > d2(chosen)));
    // Colour as no evidence: the open hand again.
    let mut cfg = *r.config();
    cfg.calibrated_colour_weight = 0.0;
    let mut r0 = Recognizer::new(cfg).unwrap();
    r0.calibrate(&v, [65, 118, 95, 146]).unwrap();
    assert_eq!(r0.process(&v).pose, Some(Pose::M5));
}

/// With a calibration, the operator's hand whose forearm is redder than its palm (sun, a
/// warm light from below) beside a bystander's hand of the same shape a little off the
/// palm's tone: by the regions' mean colours the bystander's is nearer, by their palms' the
/// operator's.
#[test]
fn with_a_calibration_palms_are_compared_not_whole_regions() {
    const ARM: [u8; 3] = [220, 154, 118];
    const OTHER: [u8; 3] = [222, 166, 140];
    let (hw, h) = (160usize, 240usize);
    let hand = drawn_hand_of(hw, h, &[(-15.0, 2.6), (15.0, 2.6)]);
    let w = 2 * hw;
    let mut px = vec![0u8; w * h * 3];
    for y in 0..h {
        for x in 0..hw {
            let at = (y * hw + x) * 3;
            let c = [hand[at], hand[at + 1], hand[at + 2]];
            // The palm disc ends 28.8 px below its centre at (80, 132).
            let operator = if c == SKIN && y > 132 + 29 { ARM } else { c };
            let other = if c == SKIN { OTHER } else { c };
            let left = (y * w + x) * 3;
            px[left..left + 3].copy_from_slice(&operator);
            px[left + hw * 3..left + hw * 3 + 3].copy_from_slice(&other);
        }
    }
    let v = ImageView::packed(&px, w as u32, h as u32, PixelFormat::Rgb8).unwrap();
    let chosen_left = |of_palm: bool| {
        let mut r = Recognizer::new(RecognizerConfig {
            calibrated_colour_of_palm: of_palm,
            ..RecognizerConfig::default()
        })
        .unwrap();
        r.calibrate(&v, [65, 118, 95, 146])
            .expect("the palm is sampled");
        let o = r.process(&v);
        assert_eq!(o.pose, Some(Pose::M2), "{:?}", o.candidates);
        let chosen = o.candidates.iter().find(|c| c.verdict == Verdict::Chosen);
        chosen.expect("a hand").bbox[2] < hw as u32
    };
    assert!(chosen_left(true), "the operator's hand");
    assert!(!chosen_left(false), "the bystander's hand");
}

/// A small open hand far up a long arm that widens toward the elbow, cut by the frame's
/// bottom edge wider than the palm: the arm's end is the deepest point of the region, and the
/// palm is still found on the hand.
#[test]
fn an_arm_wider_than_the_palm_at_the_frames_edge_does_not_take_the_palm() {
    let (w, h) = (320usize, 240usize);
    let (cx, cy, r) = (160.0f32, 60.0f32, 14.0f32);
    let mut px = vec![0u8; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f32 - cx, y as f32 - cy);
            // Forearm: 0.8 r half-width at the wrist, 1.2 r at the frame's bottom edge.
            let half = r * (0.8 + 0.4 * ((fy - r) / (h as f32 - cy - r)).clamp(0.0, 1.0));
            let mut on = fx * fx + fy * fy <= r * r || (fy > 0.0 && fx.abs() < half);
            for deg in [-80.0f32, -30.0, -10.0, 10.0, 30.0] {
                let a = deg.to_radians();
                let (ux, uy) = (a.sin(), -a.cos());
                let along = fx * ux + fy * uy;
                on |= along > 0.0 && along < r * 2.6 && (fx * uy - fy * ux).abs() < r * 0.2;
            }
            // A grey wall: a small hand on the blue one is white-balanced out of skin.
            let c = if on { SKIN } else { [90, 90, 90] };
            px[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&c);
        }
    }
    let deepest_only = RecognizerConfig {
        palm_plateau: 0.0,
        finger_max_length_ratio: 0.0,
        ..without_other_palms()
    };
    let mut plain = Recognizer::new(deepest_only).unwrap();
    let v = ImageView::packed(&px, w as u32, h as u32, PixelFormat::Rgb8).unwrap();
    let deepest = plain.process(&v);
    // The arm's end is deepest: the palm put there reads no pose, or not this one.
    assert!(
        deepest.pose != Some(Pose::M5)
            && deepest
                .hand
                .as_ref()
                .is_none_or(|h| h.palm_centre[1] > 180.0),
        "{:?} {:?}",
        deepest.pose,
        deepest.hand.as_ref().map(|h| h.palm_centre)
    );
    let o = run(&px, w as u32, h as u32);
    let hand = o.hand.as_ref().expect("a hand");
    let [px_, py] = hand.palm_centre;
    assert!(
        (px_ - cx).abs() <= 3.0 && (py - cy).abs() <= 3.0,
        "palm {:?}",
        hand.palm_centre
    );
    assert_eq!(o.pose, Some(Pose::M5), "{:?}", hand.segments);
}

/// A 60 px hand in 640 × 480, in every pixel format the shells deliver: the closer look runs
/// on each (a YUYV crop starts on a pixel pair), and the packed RGB layouts read alike.
#[test]
fn the_closer_look_reads_every_pixel_format() {
    use crate::synth::{render, Difficulty, SceneSpec};
    let (w, h) = (640u32, 480u32);
    let mut spec = SceneSpec::sample(7, Some(Pose::M5), w, h, Difficulty::Clean);
    spec.hand_len_px = 60.0;
    let mut px = Vec::new();
    render(&spec, &mut px);
    let rgb = run(&px, w, h);
    assert!(rgb.closer_look.is_some(), "{:?}", rgb.closer_look);
    assert_eq!(rgb.pose, Some(Pose::M5));
    let rgba: Vec<u8> = px.chunks(3).flat_map(|p| [p[0], p[1], p[2], 255]).collect();
    let bgra: Vec<u8> = px.chunks(3).flat_map(|p| [p[2], p[1], p[0], 255]).collect();
    for (data, format) in [(&rgba, PixelFormat::Rgba8), (&bgra, PixelFormat::Bgra8)] {
        let mut r = Recognizer::default();
        let v = ImageView::packed(data, w, h, format).unwrap();
        assert_eq!(r.process(&v), &rgb, "{format:?}");
    }
    // YUYV (BT.601, chroma of each pair's mean): the same hand, seen closer.
    let mut yuyv = Vec::with_capacity(px.len() / 3 * 2);
    for pair in px.chunks(6) {
        let luma =
            |p: &[u8]| 0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2]);
        let (y0, y1) = (luma(&pair[..3]), luma(&pair[3..]));
        let mean = |c: usize| (f32::from(pair[c]) + f32::from(pair[3 + c])) * 0.5;
        let ym = (y0 + y1) * 0.5;
        let u = 128.0 + 0.564 * (mean(2) - ym);
        let v = 128.0 + 0.713 * (mean(0) - ym);
        yuyv.extend([y0, u, y1, v].map(|c| c.round().clamp(0.0, 255.0) as u8));
    }
    let mut r = Recognizer::default();
    let v = ImageView::packed(&yuyv, w, h, PixelFormat::Yuyv).unwrap();
    let o = r.process(&v);
    let look = o.closer_look.expect("a closer look on YUYV too");
    assert_eq!(look.crop[0] % 2, 0, "{look:?}");
    assert_eq!(o.pose, Some(Pose::M5));
}

/// Paints `on(along_axis, across_axis)` (hand frame, palm radii from the palm centre; the
/// axis points up the fingers, across points to the image's right when upright) into a
/// 320 × 240 frame, the palm centre at (160, 110) with radius 16 px, the hand turned
/// `tilt_deg` clockwise. Grey wall elsewhere.
fn painted_hand(tilt_deg: f32, on: impl Fn(f32, f32) -> bool) -> Vec<u8> {
    painted_hand_of_radius(16.0, tilt_deg, on)
}

/// [`painted_hand`] with a palm radius of `r` px.
fn painted_hand_of_radius(r: f32, tilt_deg: f32, on: impl Fn(f32, f32) -> bool) -> Vec<u8> {
    let (w, h) = (320usize, 240usize);
    let (cx, cy) = (160.0f32, 110.0f32);
    let t = tilt_deg.to_radians();
    let (up, right) = ((t.sin(), -t.cos()), (t.cos(), t.sin()));
    let mut px = vec![0u8; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = ((x as f32 - cx) / r, (y as f32 - cy) / r);
            let along = fx * up.0 + fy * up.1;
            let across = fx * right.0 + fy * right.1;
            let c = if on(along, across) {
                SKIN
            } else {
                [90, 90, 90]
            };
            px[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&c);
        }
    }
    px
}

/// A finger bar in the hand frame: from the palm centre at `deg` clockwise from the axis,
/// `reach` palm radii long, 0.4 palm radii wide.
fn bar(along: f32, across: f32, deg: f32, reach: f32) -> bool {
    let a = deg.to_radians();
    let (ux, uy) = (a.sin(), a.cos());
    let l = across * ux + along * uy;
    l > 0.0 && l < reach && (across * uy - along * ux).abs() < 0.2
}

/// A sleeve cuts the forearm just below the palm circle: the stub is the hand's only
/// sign of its axis. Without the stub rule the axis falls back to image up and a hand
/// turned 35° reads its raised index as a leaning thumb.
#[test]
fn a_forearm_stub_cut_by_a_sleeve_gives_the_axis_of_a_tilted_hand() {
    let tilt = 35.0;
    let px = painted_hand(tilt, |along, across| {
        let palm = along * along + across * across <= 1.0;
        // The sleeve's edge is oblique: the stub's far corner is its tip.
        let stub = along < 0.0 && along > -1.6 - 0.5 * across && across.abs() < 0.8;
        palm || stub
            || [(-4.0f32, 2.6f32), (14.0, 2.4)]
                .iter()
                .any(|&(d, k)| bar(along, across, d, k))
    });
    let o = run(&px, 320, 240);
    let hand = o.hand.as_ref().expect("a hand");
    assert!(hand.forearm, "{hand:?}");
    assert!(
        (hand.axis_deg - tilt).abs() <= 8.0,
        "axis {}",
        hand.axis_deg
    );
    assert_eq!(o.pose, Some(Pose::M2), "{:?}", hand.segments);
    let no_stub = RecognizerConfig {
        forearm_stub_min_base_ratio: 9.0,
        ..RecognizerConfig::default()
    };
    let without = run_with(&px, no_stub);
    let axis = without.hand.as_ref().map(|h| h.axis_deg);
    assert!(axis.is_some_and(|a| (a - tilt).abs() > 20.0), "{axis:?}");
}

/// RE: the index folded and the thumb spread low, joined to the forearm by the palm's
/// corner outside the palm circle. The thumb is split off the arm and counted.
#[test]
fn a_spread_thumb_joined_to_the_forearm_is_a_finger() {
    let px = painted_hand(0.0, |along, across| {
        let d2 = along * along + across * across;
        let palm = d2 <= 1.0;
        let arm = along < 0.0 && across.abs() < 0.8;
        // The thenar web: the palm's corner between the thumb's root and the wrist.
        let a = libm::atan2f(across, along).to_degrees();
        let web = d2 <= 1.6 * 1.6 && (110.0..=180.0).contains(&a);
        let fingers = [(-30.0f32, 2.5f32), (-12.0, 2.7), (5.0, 2.8), (110.0, 2.3)];
        palm || arm || web || fingers.iter().any(|&(d, k)| bar(along, across, d, k))
    });
    let o = run(&px, 320, 240);
    let hand = o.hand.as_ref().expect("a hand");
    assert!(hand.forearm, "{hand:?}");
    assert_eq!(
        hand.segments.len(),
        4,
        "{:?} {:?} {} {}",
        hand.segments,
        hand.palm_centre,
        hand.palm_radius,
        hand.axis_deg
    );
    assert!(hand.thumb, "{:?}", hand.segments);
    assert_eq!(o.pose, Some(Pose::RE), "{:?}", hand.segments);
}

/// RE with the thumb spread so far that its tip lies below the wrist line: it leaves the
/// palm circle at the side, slim and long, so it is still the thumb.
#[test]
fn a_thumb_spread_below_the_wrist_line_still_counts() {
    let px = painted_hand(0.0, |along, across| {
        let palm = along * along + across * across <= 1.0;
        let arm = along < 0.0 && across.abs() < 0.8;
        let fingers = [(-30.0f32, 2.5f32), (-12.0, 2.7), (5.0, 2.8), (115.0, 2.6)];
        palm || arm || fingers.iter().any(|&(d, k)| bar(along, across, d, k))
    });
    let o = run(&px, 320, 240);
    let hand = o.hand.as_ref().expect("a hand");
    let thumb = hand.segments.iter().find(|s| s.thumb).expect("a thumb");
    let r = hand.palm_radius;
    let below = (thumb.tip[1] - hand.palm_centre[1]) / r;
    let line = Recognizer::default().config().finger_min_tip_ratio;
    assert!(below > line, "tip {below} palm radii below the centre");
    assert_eq!(o.pose, Some(Pose::RE), "{:?}", hand.segments);
    let off = RecognizerConfig {
        spread_thumb: SpreadThumbConfig {
            max_angle_deg: 0.0,
            ..SpreadThumbConfig::default()
        },
        ..RecognizerConfig::default()
    };
    assert_eq!(run_with(&px, off).pose, Some(Pose::M3));
}

/// The default configuration without [`OtherPalmsConfig`]'s second readings, to show what
/// a palm rule does alone.
fn without_other_palms() -> RecognizerConfig {
    RecognizerConfig {
        other_palms: OtherPalmsConfig {
            max_tried: 0,
            ..OtherPalmsConfig::default()
        },
        ..RecognizerConfig::default()
    }
}

/// Checks that `o` read `pose` from a palm centred where [`painted_hand`] paints it.
fn assert_read_at_the_painted_palm(o: &Observation, pose: Pose) {
    let hand = o.hand.as_ref().expect("a hand");
    let [x, y] = hand.palm_centre;
    assert!(
        (x - 160.0).abs() <= 3.0 && (y - 110.0).abs() <= 3.0,
        "palm {:?}",
        hand.palm_centre
    );
    assert_eq!(o.pose, Some(pose), "{:?}", hand.segments);
}

/// An open hand whose thumb, foreshortened, reaches only a third of a palm radius beyond
/// the palm circle: too short for a finger, but low at the side beside four fingers, so the
/// thumb (5, not 4). A bump as short pointing down beside the wrist is not a thumb.
#[test]
fn a_short_thumb_at_the_side_of_four_fingers_is_the_thumb() {
    let paint = |thumb_deg: f32| {
        painted_hand(0.0, move |along, across| {
            let palm = along * along + across * across <= 1.0;
            let arm = along < 0.0 && across.abs() < 0.8;
            let fingers = [(-36.0f32, 2.5f32), (-12.0, 2.8), (12.0, 2.8), (36.0, 2.5)];
            palm || arm
                || fingers.iter().any(|&(d, k)| bar(along, across, d, k))
                || bar(along, across, thumb_deg, 1.75)
        })
    };
    let o = run(&paint(70.0), 320, 240);
    let hand = o.hand.as_ref().expect("a hand");
    let thumb = hand.segments.iter().find(|g| g.thumb).expect("a thumb");
    assert!(
        thumb.length < Recognizer::default().config().finger_min_length_ratio * hand.palm_radius,
        "{thumb:?}"
    );
    assert_eq!(o.pose, Some(Pose::M5), "{:?}", hand.segments);
    let off = RecognizerConfig {
        short_thumb: ShortThumbConfig {
            min_length_ratio: 0.0,
            ..ShortThumbConfig::default()
        },
        ..RecognizerConfig::default()
    };
    assert_eq!(run_with(&paint(70.0), off).pose, Some(Pose::M4));
    assert_eq!(run(&paint(-140.0), 320, 240).pose, Some(Pose::M4));
}

/// 9 with its thumb held nearly upright: not lateral enough for the thumb rule, but half as
/// long as the fingers and set twice as far from them as they are from each other.
#[test]
fn a_short_thumb_set_apart_from_three_fingers_is_the_thumb_of_nine() {
    let px = painted_hand(0.0, |along, across| {
        let palm = along * along + across * across <= 1.0;
        let arm = along < 0.0 && across.abs() < 0.8;
        let fingers = [(-50.0f32, 2.7f32), (-30.0, 2.8), (-10.0, 2.7), (36.0, 2.0)];
        palm || arm || fingers.iter().any(|&(d, k)| bar(along, across, d, k))
    });
    let o = run(&px, 320, 240);
    let hand = o.hand.as_ref().expect("a hand");
    let thumb = hand.segments.iter().find(|g| g.thumb).expect("a thumb");
    let lateral = Recognizer::default().config().thumb_min_angle_deg;
    assert!(thumb.angle_deg.abs() < lateral, "{thumb:?}");
    assert_eq!(o.pose, Some(Pose::M9), "{:?}", hand.segments);
    let off = RecognizerConfig {
        apart_thumb: ApartThumbConfig {
            max_length_ratio: 0.0,
            ..ApartThumbConfig::default()
        },
        ..RecognizerConfig::default()
    };
    assert_eq!(run_with(&px, off).pose, Some(Pose::M4));
}

/// The mask leaking along an edge beside the hand (a sleeve's, a door's) is a protrusion as
/// long as a finger but a tenth as wide: not a finger. No counting circle crosses it as wide
/// as a run; one that bulges over a few circles has runs there, but its area over its length
/// is still far under a finger's (`finger_min_width_ratio`).
#[test]
fn a_thin_leak_beside_the_hand_is_not_a_finger() {
    // A palm of 30 px: the leak, 2 px wide, outlives the mask's clean-up; `bulge` widens it
    // to 5 px from 1.5 to 1.8 palm radii out, across three of the counting circles.
    let leaking = |bulge: bool| {
        painted_hand_of_radius(30.0, 0.0, move |along, across| {
            let palm = along * along + across * across <= 1.0;
            let arm = along < 0.0 && across.abs() < 0.8;
            let a = 75.0f32.to_radians();
            let (l, off) = (
                across * a.sin() + along * a.cos(),
                across * a.cos() - along * a.sin(),
            );
            let half = if bulge && (1.5..1.8).contains(&l) {
                0.09
            } else {
                0.035
            };
            let leak = l > 0.0 && l < 2.6 && off.abs() < half;
            palm || arm
                || leak
                || [(-12.0f32, 2.7f32), (12.0, 2.7)]
                    .iter()
                    .any(|&(d, k)| bar(along, across, d, k))
        })
    };
    let off = RecognizerConfig {
        finger_min_width_ratio: 0.0,
        ..RecognizerConfig::default()
    };
    let segments = |o: &Observation| o.hand.as_ref().map_or(0, |h| h.segments.len());
    let thin = leaking(false);
    assert_eq!(run(&thin, 320, 240).pose, Some(Pose::M2));
    let o = run_with(&thin, off);
    assert_eq!(segments(&o), 2, "{:?}", o.hand);
    let bulging = leaking(true);
    assert_eq!(run(&bulging, 320, 240).pose, Some(Pose::M2));
    let o = run_with(&bulging, off);
    assert_eq!(segments(&o), 3, "{:?}", o.hand);
}

/// A far camera sees the whole arm: its far part, wider than the palm, is the region's
/// deepest point, and the hand is one protrusion many palm radii long. The palm is found
/// again near that protrusion's tip.
#[test]
fn a_hand_at_the_end_of_an_arm_deeper_than_its_palm_is_read_at_the_hand() {
    let px = painted_hand(0.0, |along, across| {
        let palm = along * along + across * across <= 1.0;
        // The arm widens from 0.8 palm radii to 1.4 and ends inside the frame.
        let half = if along > -4.0 { 0.8 } else { 1.4 };
        let arm = (-7.5..0.0).contains(&along) && across.abs() < half;
        palm || arm
            || [(-12.0f32, 2.7f32), (12.0, 2.7)]
                .iter()
                .any(|&(d, k)| bar(along, across, d, k))
    });
    assert_read_at_the_painted_palm(&run(&px, 320, 240), Pose::M2);
    let never = RecognizerConfig {
        finger_max_length_ratio: 0.0,
        ..without_other_palms()
    };
    let deepest = run_with(&px, never);
    let at = deepest.hand.as_ref().map(|h| h.palm_centre);
    assert!(at.is_some_and(|p| p[1] > 150.0), "{at:?}");
}

/// A hand held up in front of the operator's chest (a shirt of skin colour), against the
/// empty room: the chest, twice as deep as the palm, is the region's deepest point, and
/// from there the arm and the hand are one "finger". The region's other deep part, the
/// palm, reads the hand. Without the reference the rule is off (the region could be a wall).
#[test]
fn a_hand_joined_to_the_chest_below_it_is_read_from_its_own_palm() {
    let px = painted_hand(0.0, |along, across| {
        let palm = along * along + across * across <= 1.0;
        let arm = (-5.0..0.0).contains(&along) && across.abs() < 0.7;
        let (ca, cx) = (along + 6.0, across - 0.5);
        let chest = ca * ca + cx * cx <= 2.0 * 2.0;
        palm || arm
            || chest
            || [(-20.0f32, 2.6f32), (0.0, 2.8), (20.0, 2.6)]
                .iter()
                .any(|&(d, k)| bar(along, across, d, k))
    });
    let room = painted_hand(0.0, |_, _| false);
    fn view(px: &[u8]) -> ImageView<'_> {
        ImageView::packed(px, 320, 240, PixelFormat::Rgb8).unwrap()
    }
    let read = |config: RecognizerConfig, reference: bool| {
        let mut r = Recognizer::new(config).unwrap();
        if reference {
            r.set_background(&view(&room));
        }
        r.process(&view(&px)).clone()
    };
    assert_read_at_the_painted_palm(&read(RecognizerConfig::default(), true), Pose::M3);
    for (config, reference) in [
        (without_other_palms(), true),
        (RecognizerConfig::default(), false),
    ] {
        let deepest = read(config, reference);
        let at = deepest.hand.as_ref().map(|h| h.palm_centre);
        assert!(at.is_some_and(|p| p[1] > 180.0), "{at:?}");
        assert_ne!(deepest.pose, Some(Pose::M3));
    }
}

/// Against the empty room, two fingers that the mask joins into one wide finger are told
/// apart by the darker seam between them, but only on a hand whose mask already shows two
/// fingers: one wide "finger" alone (a face, an arm) stays one.
#[test]
fn touching_fingers_are_split_at_their_seam_only_beside_another_finger() {
    let (w, h) = (320usize, 240usize);
    let (cx, cy, r) = (w as f32 * 0.5, h as f32 * 0.55, h as f32 * 0.12);
    // A bar twice a finger's width at +12°, a one-pixel seam down its middle 15 % darker.
    let paint_pair = |mut px: Vec<u8>| {
        let a = 12f32.to_radians();
        let (ux, uy) = (a.sin(), -a.cos());
        for y in 0..h {
            for x in 0..w {
                let (fx, fy) = (x as f32 - cx, y as f32 - cy);
                let (along, across) = (fx * ux + fy * uy, fx * uy - fy * ux);
                if along > 0.0 && along < r * 2.6 && across.abs() < r * 0.4 {
                    let c = if along > r * 1.2 && across.abs() < 0.8 {
                        SKIN.map(|v| (f32::from(v) * 0.85) as u8)
                    } else {
                        SKIN
                    };
                    px[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&c);
                }
            }
        }
        px
    };
    let room = WALL.repeat(w * h);
    let read = |px: &[u8], contrast: f32| {
        let cfg = RecognizerConfig {
            finger_valley_contrast: contrast,
            ..RecognizerConfig::default()
        };
        let mut rec = Recognizer::new(cfg).unwrap();
        rec.set_background(&ImageView::packed(&room, 320, 240, PixelFormat::Rgb8).unwrap());
        let o = rec
            .process(&ImageView::packed(px, 320, 240, PixelFormat::Rgb8).unwrap())
            .clone();
        assert_eq!(o.mask.background, BackgroundUse::Used);
        o.hand.map_or(0, |h| h.finger_count())
    };
    let beside = paint_pair(drawn_hand_of(w, h, &[(-40.0, 2.6)]));
    assert_eq!(
        read(&beside, 0.0),
        2,
        "the mask alone: one finger and one wide one"
    );
    assert_eq!(read(&beside, 0.08), 3, "the seam splits the wide one");
    let alone = paint_pair(drawn_hand_of(w, h, &[]));
    assert_eq!(read(&alone, 0.0), 1);
    assert_eq!(read(&alone, 0.08), 1, "a lone wide finger is not split");
}

/// A head cut by the frame's top edge: its deepest point lies a palm radius below the edge,
/// and the palm circle crosses the edge, so the two sides of the head left between the
/// circle and the edge are protrusions as long as short fingers, read as a 6 without the
/// rule. Each lies along the edge for more than its width, as a finger leaving the frame
/// does only when it meets the edge at a glancing angle.
#[test]
fn the_sides_of_a_head_cut_by_the_frame_are_not_fingers() {
    let (w, h) = (320usize, 240usize);
    let mut px = vec![0u8; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f32 - 160.0, y as f32);
            let head = (fx / 70.0).powi(2) + (fy / 50.0).powi(2) <= 1.0;
            let neck = fx.abs() < 18.0;
            let c = if head || neck { SKIN } else { [90, 90, 90] };
            px[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&c);
        }
    }
    let off = RecognizerConfig {
        finger_max_border_ratio: 0.0,
        ..RecognizerConfig::default()
    };
    let without = run_with(&px, off);
    let sides = without.hand.as_ref().map(|h| h.segments.clone());
    assert_eq!(without.pose, Some(Pose::M6), "{sides:?}");
    let with = run(&px, 320, 240);
    assert_eq!(with.pose, None, "{:?}", with.hand);
    assert_eq!(with.hand.as_ref().map(|h| h.segments.len()), Some(0));
}
