//! Rendering invariants of the synthetic hand renderer: determinism, buffer size and stride,
//! no panics on degenerate specs, and ground truth that matches the drawn pixels.

use hrc_core::pose::Pose;
use hrc_core::synth::{
    ground_truth, render, render_background, render_with_mask, Clutter, Difficulty, GroundTruth,
    Lighting, Rgb, SceneSpec, MAX_DIM,
};
use proptest::prelude::*;

const DIFFS: [Difficulty; 3] = [Difficulty::Clean, Difficulty::Typical, Difficulty::Hard];

fn all_poses() -> Vec<Option<Pose>> {
    Pose::ALL.iter().copied().map(Some).chain([None]).collect()
}

#[test]
fn same_spec_same_bytes_and_seed_changes_them() {
    for (i, p) in all_poses().into_iter().enumerate() {
        let d = DIFFS[i % 3];
        let a = SceneSpec::sample(42 + i as u64, p, 320, 240, d);
        let b = SceneSpec::sample(42 + i as u64, p, 320, 240, d);
        assert_eq!(a, b);
        let (mut x, mut y) = (Vec::new(), vec![1u8; 7]);
        let ga = render(&a, &mut x);
        let gb = render(&b, &mut y);
        assert_eq!(ga, gb);
        assert!(x == y, "{p:?}: two renders of one spec differ");
        let c = SceneSpec::sample(4242 + i as u64, p, 320, 240, d);
        let mut z = Vec::new();
        render(&c, &mut z);
        assert!(x != z, "{p:?}: different seeds gave the same frame");
    }
}

/// The empty room is the frame without the operator's hand and without people: where
/// neither was drawn it differs from the frame by sensor noise only, and it holds the
/// hand's place as room.
#[test]
fn the_empty_room_is_the_frame_without_hand_and_people() {
    for (i, p) in all_poses().into_iter().enumerate() {
        let mut spec = SceneSpec::sample(77 + i as u64, p, 160, 120, DIFFS[i % 2]);
        let (mut room, mut with_people) = (Vec::new(), Vec::new());
        render_background(&spec, &mut with_people);
        spec.clutter.people.clear();
        spec.clutter.arms.clear();
        spec.clutter.other_hands.clear();
        render_background(&spec, &mut room);
        assert!(
            room == with_people,
            "{p:?}: the people are in the empty room"
        );
        // Nothing that reaches beyond the hand's mask: blur, chroma smear, a sleeve.
        spec.blur_px = 0.0;
        spec.chroma_subsample = false;
        spec.hand.sleeve = None;
        let (mut frame, mut mask) = (Vec::new(), Vec::new());
        render_with_mask(&spec, &mut frame, &mut mask);
        render_background(&spec, &mut room);
        assert_eq!(room.len(), frame.len());
        // Noise of σ levels on each of two exposures: a difference beyond 8σ + 2 is drawing.
        let most = 8.0 * spec.noise_sigma + 2.0;
        let (mut hand, mut hand_changed) = (0, 0);
        for (k, &m) in mask.iter().enumerate() {
            let d = (0..3)
                .map(|c| (i32::from(frame[k * 3 + c]) - i32::from(room[k * 3 + c])).abs())
                .max()
                .unwrap_or(0);
            let (x, y) = ((k % 160) as i64, (k / 160) as i64);
            let near_hand = (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (u, v) = (x + dx, y + dy);
                    (0..160).contains(&u)
                        && (0..120).contains(&v)
                        && mask[(v * 160 + u) as usize] > 0
                })
            });
            if !near_hand {
                assert!(
                    d as f32 <= most,
                    "{p:?}: pixel {k} off the hand differs by {d}"
                );
            } else if m == 255 {
                hand += 1;
                hand_changed += usize::from(d > 0);
            }
        }
        assert!(
            hand > 0 && hand_changed * 2 > hand,
            "{p:?}: the hand is in the room"
        );
    }
}

#[test]
fn buffer_size_and_stride() {
    for (w, h) in [
        (320u32, 240u32),
        (1, 1),
        (3, 2),
        (0, 0),
        (0, 50),
        (50, 0),
        (17, 301),
        (640, 480),
    ] {
        let spec = SceneSpec::sample(9, Some(Pose::M5), w, h, Difficulty::Hard);
        let mut out = vec![7u8; 11];
        let mut mask = Vec::new();
        let gt = render_with_mask(&spec, &mut out, &mut mask);
        assert_eq!(out.len(), w as usize * h as usize * 3, "{w}x{h}");
        assert_eq!(mask.len(), w as usize * h as usize, "{w}x{h}");
        if w > 0 && h > 0 {
            assert!(gt.hand_box[2] < w && gt.hand_box[3] < h);
        }
    }
    // Row-major with stride = width × 3: the hand's mask pixel and its RGB pixel line up.
    let spec = SceneSpec::sample(3, Some(Pose::M5), 97, 61, Difficulty::Clean);
    let mut clean = spec.clone();
    clean.clutter = Clutter::plain(Rgb::new(0, 0, 255));
    clean.noise_sigma = 0.0;
    clean.blur_px = 0.0;
    clean.light = Lighting::default();
    let (mut out, mut mask) = (Vec::new(), Vec::new());
    render_with_mask(&clean, &mut out, &mut mask);
    for y in 0..61usize {
        for x in 0..97usize {
            let i = (y * 97 + x) * 3;
            let blue_bg = out[i] == 0 && out[i + 1] == 0 && out[i + 2] == 255;
            assert_eq!(mask[y * 97 + x] == 0, blue_bg, "pixel {x},{y}");
        }
    }
}

#[test]
fn oversized_frames_are_clamped_and_degenerate_specs_do_not_panic() {
    let mut out = Vec::new();
    let spec = SceneSpec::sample(1, Some(Pose::M2), MAX_DIM + 900, 3, Difficulty::Typical);
    assert_eq!(spec.effective_size(), (MAX_DIM, 3));
    render(&spec, &mut out);
    assert_eq!(out.len(), MAX_DIM as usize * 3 * 3);
    let mut spec = SceneSpec::sample(1, Some(Pose::M2), 2, 5000, Difficulty::Hard);
    spec.height = u32::MAX;
    render(&spec, &mut out);
    assert_eq!(out.len(), 2 * MAX_DIM as usize * 3);

    // Hard scenes of several seeds carry every kind of clutter between them.
    let bases: Vec<SceneSpec> = (0..12)
        .map(|seed| SceneSpec::sample(seed, Some(Pose::RE), 64, 48, Difficulty::Hard))
        .collect();
    assert!(
        bases.iter().any(|b| !b.clutter.people.is_empty())
            && bases.iter().any(|b| b.clutter.wall.brick.is_some())
    );
    for (base, f) in bases.iter().flat_map(|b| {
        [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -5.0, 0.0, 1.0e9].map(|f| (b, f))
    }) {
        let mut s = base.clone();
        s.hand_len_px = f;
        s.centre = (f, f);
        s.tilt_deg = f;
        s.blur_px = f;
        s.noise_sigma = f;
        s.light.level = f;
        s.light.gradient = f;
        s.hand.finger_dir_deg = [f; 5];
        s.hand.palm_width = f;
        s.hand.crease = f;
        s.light.cast = [f; 3];
        s.clutter.wall.corner_x = f;
        for b in &mut s.clutter.blocks {
            b.rect = [f; 4];
            b.frame_px = f;
        }
        for p in &mut s.clutter.people {
            p.face_centre = (f, f);
            p.face_rx = f;
            p.beard = f;
        }
        for a in &mut s.clutter.arms {
            a.radius = f;
        }
        for o in &mut s.clutter.other_hands {
            o.hand_len_px = f;
        }
        if let Some(b) = &mut s.clutter.wall.brick {
            b.width_px = f;
            b.mortar_px = f;
        }
        let gt = render(&s, &mut out);
        assert_eq!(out.len(), 64 * 48 * 3);
        assert!(gt.hand_box[2] < 64 && gt.hand_box[3] < 48);
    }
}

/// Checks one rendered frame against its ground truth; `mask` is the operator's coverage.
fn check_truth(spec: &SceneSpec, gt: &GroundTruth, out: &[u8], mask: &[u8]) {
    let (w, h) = (spec.width as usize, spec.height as usize);
    let m = |x: f32, y: f32| -> u8 {
        if x < 0.0 || y < 0.0 || x >= w as f32 || y >= h as f32 {
            return 0;
        }
        mask[y as usize * w + x as usize]
    };
    let tag = format!("{:?} seed {}", spec.pose, spec.seed);
    let (cx, cy) = gt.palm_centre;
    // The palm centre is on the hand, and the whole inscribed circle (shrunk by a pixel) is.
    assert_eq!(m(cx, cy), 255, "{tag}: palm centre off the hand");
    for k in 0..32 {
        let a = k as f32 * std::f32::consts::PI / 16.0;
        let r = (gt.palm_radius - 1.5).max(0.0);
        assert!(
            m(cx + r * a.cos(), cy + r * a.sin()) >= 250,
            "{tag}: palm circle leaves the hand"
        );
    }
    // A point somewhat outside the inscribed circle is already off the palm in some direction
    // (the radius is not underestimated); fingers and wrist may continue the hand elsewhere.
    let r_out = gt.palm_radius * 1.25 + 2.0;
    let off = (0..64).any(|k| {
        let a = k as f32 * std::f32::consts::PI / 32.0;
        m(cx + r_out * a.cos(), cy + r_out * a.sin()) < 128
    });
    assert!(off, "{tag}: palm radius {} too small", gt.palm_radius);
    // The palm-centre pixel is skin-coloured: red ≥ green ≥ blue, as every skin tone (the
    // spec's lighting is neutral here).
    let i = (cy as usize * w + cx as usize) * 3;
    let (r, g, b) = (out[i], out[i + 1], out[i + 2]);
    assert!(
        r >= g && g >= b.saturating_sub(3),
        "{tag}: palm pixel {r},{g},{b} is not skin-like"
    );
    let lum = |r: u8, g: u8, b: u8| 0.3 * f32::from(r) + 0.59 * f32::from(g) + 0.11 * f32::from(b);
    let s = spec.skin;
    let ratio = lum(r, g, b) / lum(s.r, s.g, s.b).max(1.0);
    // Palms are lighter than the back of the hand, up to ~1.7× for the darkest tones.
    assert!(
        (0.7..1.8).contains(&ratio),
        "{tag}: palm brightness {ratio} of the skin tone"
    );

    let hb = gt.hand_box;
    let in_box = |x: f32, y: f32| {
        x >= hb[0] as f32 && x <= hb[2] as f32 + 1.0 && y >= hb[1] as f32 && y <= hb[3] as f32 + 1.0
    };
    assert!(in_box(cx, cy), "{tag}: palm centre outside the hand box");
    for &(f, x, y) in &gt.fingertips {
        assert!(
            x >= 0.0 && y >= 0.0 && x < w as f32 && y < h as f32,
            "{tag}: {f:?} tip off the frame"
        );
        assert!(in_box(x, y), "{tag}: {f:?} tip outside the hand box");
        assert!(m(x, y) >= 128, "{tag}: {f:?} tip not on the hand");
        let near_edge =
            (-3i32..=3).any(|dy| (-3i32..=3).any(|dx| m(x + dx as f32, y + dy as f32) < 64));
        assert!(near_edge, "{tag}: {f:?} tip not near the hand's edge");
        let dist = ((x - cx).powi(2) + (y - cy).powi(2)).sqrt();
        assert!(
            dist > gt.palm_radius * 1.3,
            "{tag}: {f:?} tip inside the palm"
        );
    }
    // Everything of the hand outside the hand box is forearm: on the far side of the wrist
    // line from the palm centre.
    let [(ax, ay), (bx, by)] = gt.wrist;
    let (nx, ny) = (-(by - ay), bx - ax);
    let nlen = (nx * nx + ny * ny).sqrt().max(1e-3);
    let side = |x: f32, y: f32| ((x - ax) * nx + (y - ay) * ny) / nlen;
    let palm_side = side(cx, cy).signum();
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f32 + 0.5, y as f32 + 0.5);
            if mask[y * w + x] > 0 && !in_box(fx, fy) {
                assert!(
                    side(fx, fy) * palm_side < 2.0,
                    "{tag}: hand pixel {x},{y} outside the hand box"
                );
            }
        }
    }
    // The box is tight: each side touches the hand (unless clipped by the frame).
    let touches = |pred: &dyn Fn(usize, usize) -> bool| {
        (0..h).any(|y| (0..w).any(|x| pred(x, y) && mask[y * w + x] > 0))
    };
    let (x0, y0, x1, y1) = (
        hb[0] as usize,
        hb[1] as usize,
        hb[2] as usize,
        hb[3] as usize,
    );
    let inside = |x: usize, y: usize| x >= x0 && x <= x1 && y >= y0 && y <= y1;
    assert!(
        touches(&|x, y| inside(x, y) && x <= x0 + 1),
        "{tag}: box left side loose"
    );
    assert!(
        touches(&|x, y| inside(x, y) && x + 1 >= x1),
        "{tag}: box right side loose"
    );
    assert!(
        touches(&|x, y| inside(x, y) && y <= y0 + 1),
        "{tag}: box top loose"
    );
    assert!(
        touches(&|x, y| inside(x, y) && y + 1 >= y1),
        "{tag}: box bottom loose"
    );
}

#[test]
fn ground_truth_matches_the_pixels() {
    let mut n = 0;
    for (i, p) in all_poses().into_iter().cycle().take(15 * 24).enumerate() {
        let d = DIFFS[i % 3];
        let (w, h) = [(320u32, 240u32), (160, 120), (100, 100), (640, 480)][i / 15 % 4];
        let mut spec = SceneSpec::sample(1000 + i as u64, p, w, h, d);
        // Neutral light and no noise so the colour check is about the skin, not the camera.
        spec.light = Lighting::default();
        spec.noise_sigma = 0.0;
        let (mut out, mut mask) = (Vec::new(), Vec::new());
        let gt = render_with_mask(&spec, &mut out, &mut mask);
        assert_eq!(gt, ground_truth(&spec));
        check_truth(&spec, &gt, &out, &mask);
        n += 1;
    }
    assert_eq!(n, 360);
}

/// Euclidean distance transform of `mask >= 128`: per pixel, the distance from its centre
/// to the nearest pixel centre outside (brute force over the boundary: fine at test sizes).
fn distance_transform(mask: &[u8], w: usize, h: usize) -> Vec<f32> {
    let inside = |x: i64, y: i64| {
        x >= 0
            && y >= 0
            && (x as usize) < w
            && (y as usize) < h
            && mask[y as usize * w + x as usize] >= 128
    };
    let mut edge = Vec::new();
    for y in -1..=h as i64 {
        for x in -1..=w as i64 {
            if !inside(x, y)
                && [(1, 0), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .any(|(dx, dy)| inside(x + dx, y + dy))
            {
                edge.push((x as f32, y as f32));
            }
        }
    }
    let mut dt = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            if mask[y * w + x] >= 128 {
                let (fx, fy) = (x as f32, y as f32);
                let d2 = edge
                    .iter()
                    .map(|&(ex, ey)| (ex - fx).powi(2) + (ey - fy).powi(2))
                    .fold(f32::MAX, f32::min);
                dt[y * w + x] = d2.sqrt();
            }
        }
    }
    dt
}

#[test]
fn palm_centre_is_the_distance_transform_maximum() {
    // What the recogniser's step 4 finds on a perfect skin mask (hand and forearm): the
    // distance transform at the palm centre is its maximum (up to the pixel grid; the
    // maximum can be a ridge, so positions along it are equally right), and its value is
    // the palm radius.
    for (i, p) in all_poses().into_iter().enumerate() {
        for k in 0..3u64 {
            let spec = SceneSpec::sample(500 + 3 * i as u64 + k, p, 160, 120, DIFFS[k as usize]);
            let (mut out, mut mask) = (Vec::new(), Vec::new());
            let gt = render_with_mask(&spec, &mut out, &mut mask);
            let dt = distance_transform(&mask, 160, 120);
            let max = dt.iter().copied().fold(0.0f32, f32::max);
            let (cx, cy) = (gt.palm_centre.0 as usize, gt.palm_centre.1 as usize);
            let at_centre = dt[cy * 160 + cx];
            let r = gt.palm_radius;
            assert!(
                at_centre >= max - 1.5,
                "{p:?} #{k}: DT {at_centre:.1} at the palm centre, max {max:.1}"
            );
            assert!(
                (max - r).abs() <= 0.08 * r + 1.0,
                "{p:?} #{k}: DT max {max:.1} vs palm radius {r:.1}"
            );
        }
    }
}

#[test]
fn spec_and_truth_round_trip_through_json() {
    let spec = SceneSpec::sample(77, Some(Pose::RB), 320, 240, Difficulty::Hard);
    let js = serde_json::to_string(&spec).unwrap();
    let back: SceneSpec = serde_json::from_str(&js).unwrap();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let ga = render(&spec, &mut a);
    let gb = render(&back, &mut b);
    assert!(a == b);
    let gjs = serde_json::to_string(&ga).unwrap();
    let gback: GroundTruth = serde_json::from_str(&gjs).unwrap();
    assert_eq!(gback, gb);
}

#[test]
fn forearm_enters_from_the_bottom_or_a_lower_side() {
    for (i, p) in all_poses().into_iter().cycle().take(90).enumerate() {
        let d = DIFFS[i % 3];
        let mut spec = SceneSpec::sample(7000 + i as u64, p, 320, 240, d);
        let tilt = spec.tilt_deg;
        assert!(tilt.abs() <= if d == Difficulty::Clean { 10.0 } else { 35.0 });
        assert!(spec.hand_len_px >= 60.0 - 1e-3 && spec.hand_len_px <= 240.0);
        spec.hand.sleeve = None;
        let (mut out, mut mask) = (Vec::new(), Vec::new());
        let gt = render_with_mask(&spec, &mut out, &mut mask);
        // Some skin touches the frame border, below the wrist line and not at the top edge.
        let [(ax, ay), (bx, by)] = gt.wrist;
        let (cx, cy) = gt.palm_centre;
        let side = |x: f32, y: f32| ((x - ax) * -(by - ay) + (y - ay) * (bx - ax)).signum();
        let palm = side(cx, cy);
        let mut border = Vec::new();
        for x in 0..320 {
            border.push((x, 239));
        }
        for y in 0..240 {
            border.push((0, y));
            border.push((319, y));
        }
        let enters = border.iter().any(|&(x, y)| {
            mask[y * 320 + x] > 128 && side(x as f32 + 0.5, y as f32 + 0.5) != palm && y as f32 > cy
        });
        assert!(
            enters,
            "{p:?} seed {}: the forearm does not reach the bottom or a lower side",
            spec.seed
        );
        assert!(
            (0..320).all(|x| mask[x] == 0),
            "{p:?} seed {}: skin on the top edge",
            spec.seed
        );
    }
}

/// FNV-1a, 64 bit: a stable fingerprint of a frame.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Pins the exact bytes of three sampled frames. A wasm or other-target build must give the
/// same fingerprints (the parity harness can reuse these; a wasm32-unknown-unknown build run
/// under Node gave the same values as x86_64 for these and 45 more scenes). When the renderer or the sampler
/// is changed on purpose, update the constants from the failure message and say so in the
/// commit.
#[test]
fn golden_fingerprints() {
    let cases = [
        (Some(Pose::RB), Difficulty::Clean, 11u64),
        (Some(Pose::M9), Difficulty::Typical, 12),
        (None, Difficulty::Hard, 13),
    ];
    let got: Vec<u64> = cases
        .iter()
        .map(|&(p, d, seed)| {
            let spec = SceneSpec::sample(seed, p, 160, 120, d);
            let mut out = Vec::new();
            render(&spec, &mut out);
            fnv1a(&out)
        })
        .collect();
    let want: [u64; 3] = [0x2b0ebf76a3ddd1d1, 0x18c382e00c17d738, 0xd2e372391dc24238];
    assert_eq!(got, want, "frame fingerprints changed: {got:#018x?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn any_sampled_scene_renders_to_size(seed in any::<u64>(), pi in 0usize..15, di in 0usize..3,
                                         w in 0u32..200, h in 0u32..200) {
        let p = all_poses()[pi];
        let spec = SceneSpec::sample(seed, p, w, h, DIFFS[di]);
        let mut out = Vec::new();
        let gt = render(&spec, &mut out);
        prop_assert_eq!(out.len(), (w * h * 3) as usize);
        if w > 0 && h > 0 {
            prop_assert!(gt.hand_box[0] <= gt.hand_box[2] && gt.hand_box[2] < w);
            prop_assert!(gt.hand_box[1] <= gt.hand_box[3] && gt.hand_box[3] < h);
        }
    }
}
