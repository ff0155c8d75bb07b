//! Templates taught from a real photo (../shared/data/part-photos): `parts templates --image
//! --mask` on the training photo, `parts detect` on a photo of the same part turned in a
//! scene, and the place and turn checked against values measured independently. Skips with
//! a notice when the data is absent (a user's clone). Also the photo path's error messages.

mod cli_util;
use cli_util::station;

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    cli_util::scratch("part-photos", name)
}

/// `parts templates --image IMAGE --mask MASK [EXTRA…] --out OUT`.
fn teach(image: &Path, mask: &Path, extra: &[&str], out: &Path) -> std::process::Output {
    station()
        .args(["parts", "templates", "--image"])
        .arg(image)
        .arg("--mask")
        .arg(mask)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn case_dir() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/part-photos/case1");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!(
            "skipped: {} not found (the part-photo test needs ../shared/data)",
            d.display()
        );
        None
    }
}

/// The mask a user makes for train.png, a screenshot of the part on a saturated white
/// backlight (with a drawn box, labels and window chrome): pixels with grey level below 250,
/// opened with a 3 × 3 square (the 1-pixel box and label strokes go), the largest
/// 4-connected component (the part), its holes filled (background is what a flood from the
/// image border reaches).
fn user_mask(photo: &Path) -> image::GrayImage {
    let grey = image::open(photo).unwrap().to_luma8();
    let (w, h) = grey.dimensions();
    let (w, h) = (w as usize, h as usize);
    let dark: Vec<bool> = grey.as_raw().iter().map(|&g| g < 250).collect();
    let at = |m: &[bool], x: isize, y: isize| {
        x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h && m[y as usize * w + x as usize]
    };
    let filter = |m: &[bool], all: bool| -> Vec<bool> {
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as isize, (i / w) as isize);
                let mut n = (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)));
                if all {
                    n.all(|(dx, dy)| at(m, x + dx, y + dy))
                } else {
                    n.any(|(dx, dy)| at(m, x + dx, y + dy))
                }
            })
            .collect()
    };
    let opened = filter(&filter(&dark, true), false);
    // 4-connected components by flood fill; returns the pixels of each seed's component.
    let flood = |m: &[bool], seed: usize, seen: &mut [bool]| -> Vec<usize> {
        let mut out = vec![seed];
        let mut queue = VecDeque::from([seed]);
        seen[seed] = true;
        while let Some(i) = queue.pop_front() {
            let (x, y) = ((i % w) as isize, (i / w) as isize);
            for (nx, ny) in [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)] {
                if at(m, nx, ny) && !seen[ny as usize * w + nx as usize] {
                    let j = ny as usize * w + nx as usize;
                    seen[j] = true;
                    out.push(j);
                    queue.push_back(j);
                }
            }
        }
        out
    };
    let mut seen = vec![false; w * h];
    let mut largest = Vec::new();
    for i in 0..w * h {
        if opened[i] && !seen[i] {
            let c = flood(&opened, i, &mut seen);
            if c.len() > largest.len() {
                largest = c;
            }
        }
    }
    let mut part = vec![false; w * h];
    for i in largest {
        part[i] = true;
    }
    let outside: Vec<bool> = part.iter().map(|p| !p).collect();
    let mut background = vec![false; w * h];
    for i in 0..w * h {
        let (x, y) = (i % w, i / w);
        if (x == 0 || y == 0 || x == w - 1 || y == h - 1) && outside[i] && !background[i] {
            flood(&outside, i, &mut background);
        }
    }
    let data = background
        .iter()
        .map(|&b| if b { 0 } else { 255 })
        .collect();
    image::GrayImage::from_raw(w as u32, h as u32, data).unwrap()
}

/// Where the mask's centroid and its x direction lie in test.png, measured once with
/// OpenCV 4 (opencv-contrib-python-headless), independently of our detector: SIFT features
/// of train.png inside this mask matched to test.png (Lowe ratio 0.75: 425 matches),
/// `cv2.estimateAffinePartial2D` with RANSAC (3 px): 413 inliers, scale 1.009, rotation
/// atan2(M[1,0], M[0,0]) = 19.64° (image space, y down: clockwise on screen), the mask's
/// centroid (314.2, 242.6) in train.png mapped to (312.26, 256.77). A homography fitted to
/// the same matches gives (312.24, 256.77) and 19.63°; the plate's top edge, read by hand
/// from (178, 73) to (432, 160), slopes 18.9°.
const EXPECTED_CENTRE_PX: [f64; 2] = [312.26, 256.77];
const EXPECTED_ROTATION_DEG: f64 = 19.64;

#[test]
fn a_part_taught_from_a_photo_is_found_turned_in_a_scene() {
    let Some(case) = case_dir() else { return };
    let dir = scratch("case1");
    let mask = dir.join("MASK.png");
    let m = user_mask(&case.join("train.png"));
    let area = m.as_raw().iter().filter(|&&v| v != 0).count();
    // The part's silhouette, about 412 × 270 px less the cut corners.
    assert!((95_000..115_000).contains(&area), "mask area {area}");
    m.save(&mask).unwrap();
    let templates = dir.join("templates");
    let out = teach(&case.join("train.png"), &mask, &[], &templates);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let list = std::fs::read_to_string(templates.join("templates.jsonl")).unwrap();
    // 72 rotations × 5 scales by default, named after the photo.
    assert_eq!(list.lines().count(), 360);
    let first: serde_json::Value = serde_json::from_str(list.lines().next().unwrap()).unwrap();
    assert_eq!(first["part"], "train");
    assert!(templates.join("0359.png").is_file() && templates.join("0359_mask.png").is_file());

    let out = station()
        .args(["parts", "detect", "--json", "--templates"])
        .arg(&templates)
        .arg(case.join("test.png"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let part = &line["parts"][0];
    eprintln!("found: {part}");
    assert_eq!(part["visible"], true, "{part}");
    let centre = [
        part["centre_px"][0].as_f64().unwrap(),
        part["centre_px"][1].as_f64().unwrap(),
    ];
    let rotation = part["rotation_deg"].as_f64().unwrap();
    let off = (centre[0] - EXPECTED_CENTRE_PX[0]).hypot(centre[1] - EXPECTED_CENTRE_PX[1]);
    assert!(
        off < 10.0,
        "centre {centre:?}, expected {EXPECTED_CENTRE_PX:?}"
    );
    let turn = (rotation - EXPECTED_ROTATION_DEG + 180.0).rem_euclid(360.0) - 180.0;
    assert!(
        turn.abs() < 8.0,
        "rotation {rotation}°, expected {EXPECTED_ROTATION_DEG}°"
    );
}

#[test]
fn photo_errors_name_the_file() {
    let dir = scratch("errors");
    let photo = dir.join("part.png");
    image::RgbImage::from_pixel(40, 30, image::Rgb([200, 50, 50]))
        .save(&photo)
        .unwrap();
    let small = dir.join("small_mask.png");
    image::GrayImage::from_pixel(20, 30, image::Luma([255]))
        .save(&small)
        .unwrap();
    let empty = dir.join("empty_mask.png");
    image::GrayImage::from_pixel(40, 30, image::Luma([0]))
        .save(&empty)
        .unwrap();
    let missing = dir.join("missing.png");
    let cases: [(&Path, &Path, &str); 4] = [
        (&missing, &empty, "missing.png"),
        (&photo, &missing, "missing.png"),
        (&photo, &small, "small_mask.png is 20×30"),
        (&photo, &empty, "empty_mask.png is empty"),
    ];
    for (image, mask, expect) in cases {
        let out = teach(image, mask, &[], &dir.join("out"));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{image:?} {mask:?}");
        assert!(err.contains(expect), "{expect:?} not in: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let block = dir.join("block_mask.png");
    image::GrayImage::from_fn(40, 30, |x, y| {
        image::Luma([if (10..30).contains(&x) && (5..25).contains(&y) {
            255
        } else {
            0
        }])
    })
    .save(&block)
    .unwrap();
    let out = teach(&photo, &block, &["--scales", "1,0"], &dir.join("out"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("scale 0"), "{err}");
    let extra = [
        "--part",
        "bracket",
        "--rotation-step",
        "90",
        "--scales",
        "1",
    ];
    let out = teach(&photo, &block, &extra, &dir.join("out"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let list = std::fs::read_to_string(dir.join("out/templates.jsonl")).unwrap();
    assert_eq!(list.lines().count(), 4);
    assert!(list.lines().all(|l| l.contains("\"part\":\"bracket\"")));
}
