//! `assembly understand` end to end on a synthetic demonstration of a seed never used for
//! fitting: per-frame JSON lines and segments, the fused classifier ahead of each half, the
//! shaft's pose after screwing at the plate's hole; bad videos and truth files refused with
//! a message and no plot half-written.

mod cli_util;
use cli_util::{failed, station};

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn scratch(name: &str) -> PathBuf {
    cli_util::scratch("understand", name)
}

/// The demonstration of seed 201 (fitting uses 1–8, judging 101–110), rendered once.
fn demo() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch("demo201");
        let out = station()
            .args(["assembly", "render", "--demo", "--seed", "201", "--out"])
            .arg(&dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        dir
    })
}

/// The first `n` frames of the demonstration, with their truth lines and the calibration,
/// in a scratch directory (for checks that need a real take but not all of it).
fn demo_prefix(n: usize) -> PathBuf {
    let dir = scratch(&format!("prefix{n}"));
    let bytes = std::fs::read(demo().join("video.y4m")).unwrap();
    let header = bytes.iter().position(|&b| b == b'\n').unwrap() + 1;
    let frame = 640 * 480 * 3 / 2 + 6;
    std::fs::write(dir.join("video.y4m"), &bytes[..header + n * frame]).unwrap();
    let truth = std::fs::read_to_string(demo().join("truth.jsonl")).unwrap();
    let lines: Vec<&str> = truth.lines().take(n).collect();
    std::fs::write(dir.join("truth.jsonl"), lines.join("\n") + "\n").unwrap();
    std::fs::copy(demo().join("camera.json"), dir.join("camera.json")).unwrap();
    dir
}

struct Run {
    frames: Vec<serde_json::Value>,
    segments: Vec<serde_json::Value>,
    accuracy: f64,
    stderr: String,
}

fn understand(extra: &[&str]) -> Run {
    let out = station()
        .args(["assembly", "understand", "--json", "--joints", "truth"])
        .args(extra)
        .arg(demo())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{stderr}");
    let (mut frames, mut segments) = (Vec::new(), Vec::new());
    for line in String::from_utf8(out.stdout).unwrap().lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        if v.get("segment").is_some() {
            segments.push(v["segment"].clone());
        } else {
            assert!(segments.is_empty(), "frame lines come before segment lines");
            frames.push(v);
        }
    }
    let truth: Vec<String> = std::fs::read_to_string(demo().join("truth.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["class"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(frames.len(), truth.len());
    let right = frames
        .iter()
        .zip(&truth)
        .filter(|(f, t)| f["class"].as_str() == Some(t.as_str()))
        .count();
    let accuracy = right as f64 / truth.len() as f64;
    println!(
        "{extra:?}: frame accuracy {:.1} % ({stderr})",
        100.0 * accuracy
    );
    Run {
        frames,
        segments,
        accuracy,
        stderr,
    }
}

/// The frame accuracy (a fraction) on the `compare: features NAME:` line of `stderr`.
fn compared(stderr: &str, name: &str) -> f64 {
    let prefix = format!("compare: features {name}: frame accuracy ");
    let line = stderr
        .lines()
        .find_map(|l| l.strip_prefix(prefix.as_str()))
        .unwrap_or_else(|| panic!("no {prefix:?} line in {stderr}"));
    let percent: f64 = line.split(' ').next().unwrap().parse().unwrap();
    percent / 100.0
}

#[test]
fn fusion_understands_an_unseen_demonstration_better_than_either_half() {
    // One pass over the video: the fused run, with each half's score beside it.
    let both = understand(&["--compare"]);
    for (i, f) in both.frames.iter().enumerate() {
        assert_eq!(f["frame"], i);
        let p = &f["p"];
        let sum: f64 = ["screw", "insert", "other"]
            .iter()
            .map(|c| p[c].as_f64().unwrap())
            .sum();
        assert!((sum - 1.0).abs() < 0.01, "{f}");
    }
    // Judged on seeds 101–110 the fused mean was well above this (the closing note has
    // the figure); one take varies more, so the floor is lower.
    assert!(
        both.accuracy >= 0.88,
        "fused frame accuracy {:.3}",
        both.accuracy
    );
    let (hand, parts) = (
        compared(&both.stderr, "hand"),
        compared(&both.stderr, "parts"),
    );
    assert!((compared(&both.stderr, "both") - both.accuracy).abs() < 0.001);
    assert!(
        both.accuracy > hand && both.accuracy > parts,
        "both {:.3}, hand {hand:.3}, parts {parts:.3}",
        both.accuracy,
    );
    // --compare scores a half as that half's own run would (the hand's run is cheap).
    let hand_alone = understand(&["--features", "hand"]);
    assert!(
        (hand_alone.accuracy - hand).abs() < 0.001,
        "{hand} vs {}",
        hand_alone.accuracy
    );

    let classes: Vec<&str> = both
        .segments
        .iter()
        .map(|s| s["class"].as_str().unwrap())
        .collect();
    assert!(
        classes.contains(&"screw") && classes.contains(&"insert"),
        "{classes:?}"
    );
    let screw = both
        .segments
        .iter()
        .find(|s| s["class"] == "screw")
        .unwrap();
    assert_eq!(screw["parts"], serde_json::json!(["shaft", "base"]));
    // After screwing, the shaft stands in the plate's hole at (−50, −20) of its frame.
    let shaft = screw["after"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["part"] == "shaft")
        .unwrap();
    assert_eq!(shaft["frame"], "base");
    let (x, y) = (
        shaft["x_mm"].as_f64().unwrap(),
        shaft["y_mm"].as_f64().unwrap(),
    );
    assert!(
        (x + 50.0).abs() < 10.0 && (y + 20.0).abs() < 10.0,
        "shaft after screwing at {x}, {y}"
    );
}

#[test]
fn the_table_and_the_plot_for_people() {
    let dir = scratch("plot");
    let svg = dir.join("p.svg");
    let out = station()
        // The hand alone: no parts detection, so this check stays quick.
        .args([
            "assembly",
            "understand",
            "--joints",
            "truth",
            "--features",
            "hand",
            "--plot",
        ])
        .arg(&svg)
        .arg(demo().join("video.y4m"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8(out.stdout).unwrap();
    assert!(
        table.lines().next().unwrap().starts_with("class"),
        "{table}"
    );
    assert!(
        table.contains("screw") && table.contains("shaft+base"),
        "{table}"
    );
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(svg.matches("<path").count(), 3);
    assert!(svg.contains(">truth<"));
}

#[test]
fn bad_videos_and_truth_files_are_refused_and_nothing_is_written() {
    let dir = scratch("bad");
    let svg = dir.join("p.svg");
    let run = |video: &Path| {
        failed(
            station()
                .args(["assembly", "understand", "--joints", "truth", "--plot"])
                .arg(&svg)
                .arg(video)
                .output()
                .unwrap(),
        )
    };
    // Not a video.
    let junk = dir.join("junk.y4m");
    std::fs::write(&junk, b"this is not a video\n").unwrap();
    let err = run(&junk);
    assert!(err.contains("junk.y4m"), "{err}");
    // A directory without a video.
    assert!(run(&dir).contains("no video"));
    // Truncated: half of the second frame.
    let cut = scratch("cut");
    let bytes = std::fs::read(demo().join("video.y4m")).unwrap();
    let frame = 640 * 480 * 3 / 2 + 6;
    let header = bytes.iter().position(|&b| b == b'\n').unwrap() + 1;
    std::fs::write(cut.join("video.y4m"), &bytes[..header + frame + frame / 2]).unwrap();
    for f in ["truth.jsonl", "camera.json"] {
        std::fs::copy(demo().join(f), cut.join(f)).unwrap();
    }
    let err = run(&cut);
    assert!(err.contains("frame 1"), "{err}");
    // A truth file of another length, and one with a broken line.
    let short = scratch("short");
    std::fs::copy(demo().join("camera.json"), short.join("camera.json")).unwrap();
    std::fs::write(short.join("video.y4m"), &bytes[..header + 2 * frame]).unwrap();
    std::fs::write(
        short.join("truth.jsonl"),
        "{\"frame\":0,\"class\":\"other\"}\n",
    )
    .unwrap();
    let err = run(&short);
    assert!(err.contains("truth.jsonl"), "{err}");
    std::fs::write(
        short.join("truth.jsonl"),
        "{\"frame\":0,\"class\":\"spin\"}\n{}\n",
    )
    .unwrap();
    let err = run(&short);
    assert!(err.contains("line 1"), "{err}");
    assert!(!svg.exists(), "no plot after a failure");
    // --compare runs all three feature sets, against a truth.
    let compare = |extra: &[&str], video: &Path| {
        failed(
            station()
                .args(["assembly", "understand", "--compare", "--joints", "truth"])
                .args(extra)
                .arg(video)
                .output()
                .unwrap(),
        )
    };
    assert!(compare(&["--features", "hand"], demo()).contains("leave out --features"));
    std::fs::remove_file(short.join("truth.jsonl")).unwrap();
    assert!(compare(&[], &short).contains("truth.jsonl"));
}

#[test]
fn the_net_path_and_the_live_camera_fail_or_run_with_a_reason() {
    // --joints net on the synthetic take: runs when the model is here (the drawn hands may
    // not be read), and says what is missing when it is not.
    let out = station()
        .args([
            "assembly",
            "understand",
            "--json",
            "--features",
            "hand",
            "--joints",
            "net",
        ])
        .arg(demo_prefix(45))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!err.contains("panicked"), "{err}");
    if out.status.success() {
        assert!(err.contains("hand in"), "{err}");
    } else {
        assert!(err.contains("fetch-model"), "{err}");
    }
    // A camera that is not there.
    let err = failed(
        station()
            .args([
                "assembly",
                "live",
                "--features",
                "parts",
                "--camera",
                "/dev/hrc-no-such-camera",
            ])
            .output()
            .unwrap(),
    );
    assert!(err.contains("/dev/hrc-no-such-camera"), "{err}");
}
