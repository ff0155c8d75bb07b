//! `assembly motion` and `assembly fit` on point tracks, as a user runs them: the shipped
//! parameters on the held-out half of the real tracks, a fit that writes a file the other
//! commands load, and bad track or parameter files refused with a message and nothing
//! written.

mod cli_util;
use cli_util::{failed, station};

use std::path::{Path, PathBuf};
use std::process::Output;

fn scratch(name: &str) -> PathBuf {
    cli_util::scratch("assembly-tracks", name)
}

fn real_tracks() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/hand-tracks/tracks.csv");
    if p.is_file() {
        Some(p)
    } else {
        println!(
            "NOTICE: {} is absent; the real-track checks are skipped",
            p.display()
        );
        None
    }
}

fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Accuracy of `motion --json` lines that carry a truth.
fn accuracy(json_lines: &str) -> (usize, usize) {
    let (mut right, mut n) = (0, 0);
    for line in json_lines.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let p = &v["p"];
        let sum: f64 = ["screw", "insert", "other"]
            .iter()
            .map(|c| p[c].as_f64().unwrap())
            .sum();
        assert!((sum - 1.0).abs() < 0.01, "{line}");
        if let Some(t) = v["truth"].as_str() {
            n += 1;
            right += usize::from(v["class"].as_str() == Some(t));
        }
    }
    (right, n)
}

#[test]
fn the_shipped_model_classifies_the_held_out_real_tracks() {
    let Some(tracks) = real_tracks() else { return };
    // The shipped file was fitted on the even rows (scripts/fit-assembly.sh); the odd rows
    // judge it. Judged 744/753 = 98.8 % when fitted; the floor sits a little under.
    let out = ok(station()
        .args(["assembly", "motion", "--json", "--rows", "odd"])
        .arg(&tracks)
        .output()
        .unwrap());
    let (right, n) = accuracy(&out);
    assert!(n > 700, "{n} odd rows");
    let acc = right as f64 / n as f64;
    println!("held-out real tracks: {right}/{n} = {:.1} %", 100.0 * acc);
    assert!(acc >= 0.97, "{right}/{n}");
}

#[test]
fn a_fit_writes_a_file_that_motion_loads_and_that_judges_the_other_half() {
    let Some(tracks) = real_tracks() else { return };
    let dir = scratch("fit");
    let params = dir.join("p.json");
    let out = station()
        .args([
            "assembly", "fit", "--rows", "odd", "--note", "odd rows", "--out",
        ])
        .arg(&params)
        .arg(&tracks)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{err}");
    assert!(err.contains("still_extent"), "{err}");
    let text = std::fs::read_to_string(&params).unwrap();
    assert!(text.contains("\"odd rows\""));
    let out = ok(station()
        .args(["assembly", "motion", "--json", "--rows", "even", "--params"])
        .arg(&params)
        .arg(&tracks)
        .output()
        .unwrap());
    let (right, n) = accuracy(&out);
    assert!(
        right as f64 >= 0.96 * n as f64,
        "fit on odd, judged on even: {right}/{n}"
    );
}

#[test]
fn tracks_without_class_or_header_are_classified() {
    let dir = scratch("plain");
    let file = dir.join("t.csv");
    // A circle, a line and a still point, in fractions of a 960×540 frame.
    let circle: Vec<String> = (0..16)
        .flat_map(|k| {
            let a = k as f64 * 0.4;
            [
                format!("{:.5}", 0.05 * a.cos()),
                format!("{:.5}", 0.09 * a.sin()),
            ]
        })
        .collect();
    let line: Vec<String> = (0..16)
        .flat_map(|k| [format!("{:.5}", 0.01 * k as f64), "0".into()])
        .collect();
    let still: Vec<String> = (0..32).map(|_| "0".to_string()).collect();
    std::fs::write(
        &file,
        [circle.join(","), line.join(","), still.join(",")].join("\n"),
    )
    .unwrap();
    let out = ok(station()
        .args(["assembly", "motion", "--json"])
        .arg(&file)
        .output()
        .unwrap());
    let classes: Vec<String> = out
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["class"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(classes, ["screw", "insert", "other"]);
    let table = ok(station()
        .args(["assembly", "motion"])
        .arg(&file)
        .output()
        .unwrap());
    assert!(table.lines().next().unwrap().contains("insert"), "{table}");
}

#[test]
fn bad_track_files_are_refused_with_the_line() {
    let dir = scratch("bad");
    let cases: [(&str, &str); 5] = [
        ("empty.csv", ""),
        (
            "nan.csv",
            "x0,y0,x1,y1,x2,y2,x3,y3,x4,y4,x5,y5,x6,y6\n0,0,0,0,0,0,0,0,0,0,0,0,0,zz\n",
        ),
        ("short.csv", "x0,y0,x1,y1\n0,0,1,1\n"),
        ("ragged.csv", "0,0,1,1,2,2,3,3,4,4,5,5,6,6\n0,0,1\n"),
        ("class.csv", "class,x0,y0\nspin,0,0\n"),
    ];
    for (name, text) in cases {
        let f = dir.join(name);
        std::fs::write(&f, text).unwrap();
        let err = failed(
            station()
                .args(["assembly", "motion"])
                .arg(&f)
                .output()
                .unwrap(),
        );
        assert!(
            err.contains("line") || err.contains("too short"),
            "{name}: {err}"
        );
    }
    let err = failed(
        station()
            .args(["assembly", "motion"])
            .arg(dir.join("missing.csv"))
            .output()
            .unwrap(),
    );
    assert!(err.contains("missing.csv"), "{err}");
}

#[test]
fn a_failed_fit_writes_nothing_and_a_bad_params_file_is_refused() {
    let dir = scratch("fail");
    let tracks = dir.join("unlabelled.csv");
    std::fs::write(
        &tracks,
        "x0,y0,x1,y1,x2,y2,x3,y3,x4,y4,x5,y5,x6,y6\n0,0,0,0,0,0,0,0,0,0,0,0,0,0\n",
    )
    .unwrap();
    let out = dir.join("p.json");
    let err = failed(
        station()
            .args(["assembly", "fit", "--out"])
            .arg(&out)
            .arg(&tracks)
            .output()
            .unwrap(),
    );
    assert!(err.contains("class"), "{err}");
    assert!(!out.exists());
    let only_other = dir.join("other.csv");
    std::fs::write(
        &only_other,
        "class,x0,y0,x1,y1,x2,y2,x3,y3,x4,y4,x5,y5,x6,y6\nother,0,0,0,0,0,0,0,0,0,0,0,0,0,0\n",
    )
    .unwrap();
    let err = failed(
        station()
            .args(["assembly", "fit", "--out"])
            .arg(&out)
            .arg(&only_other)
            .output()
            .unwrap(),
    );
    assert!(err.contains("every class"), "{err}");
    assert!(!out.exists());

    for (name, text, want) in [
        ("v9.json", "{\"version\": 9}", "version 9"),
        ("junk.json", "not json", "not valid"),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let err = failed(
            station()
                .args(["assembly", "motion", "--params"])
                .arg(&p)
                .arg(&only_other)
                .output()
                .unwrap(),
        );
        assert!(err.contains(want), "{name}: {err}");
    }
}
