//! `bfp analyze` over several recordings: the same results with --jobs 1
//! and --jobs 2, each recording's part equal to its own `bfp analyze`,
//! every event and summary naming its recording, folders expanded, -o and
//! --plot refused; `bfp kinetics` on the recordings equal to `bfp kinetics`
//! on the events `bfp analyze --events --csv` wrote of them.
#![cfg(feature = "ros")]

use std::path::{Path, PathBuf};

use bfp_force::scene::Params;
use bfp_force::tools::analyze_batch::{random_cycles, write_session};

mod common;
use common::{bfp, parse_json as json};

fn dir(name: &str) -> PathBuf {
    common::scratch_dir("batch", name)
}

fn ok(args: &[&str]) -> String {
    let (rc, out, err) = bfp(args);
    assert_eq!(rc, 0, "{args:?}: {err}");
    out
}

/// Three recordings of the inputs only (so every analysis re-analyses).
fn recordings(d: &Path) -> Vec<String> {
    let params = Params::default();
    (0..3)
        .map(|k| {
            let f = d.join(format!("session-{k}.mcap"));
            write_session(&f, &params, &random_cycles(6, 40 + k), k).unwrap();
            f.to_str().unwrap().to_string()
        })
        .collect()
}

#[test]
fn several_recordings_give_the_same_results_whatever_the_thread_count() {
    let d = dir("jobs");
    let files = recordings(&d);
    let mut args = vec!["analyze"];
    args.extend(files.iter().map(String::as_str));
    args.extend(["--events", "--json", "--tier", "exact"]);
    let one = ok(&[args.as_slice(), &["--jobs", "1"]].concat());
    let two = ok(&[args.as_slice(), &["--jobs", "2"]].concat());
    assert_eq!(one, two);
    let all = json(&one);
    let all = all.as_array().unwrap();
    // Each recording's events, in input order, as its own analysis gives
    // them, with its `recording`.
    let mut at = 0;
    for f in &files {
        let own = json(&ok(&[
            "analyze", f, "--events", "--json", "--tier", "exact",
        ]));
        let own = own.as_array().unwrap();
        assert!(own.len() >= 3, "{f}: {own:?}");
        assert!(own.iter().all(|e| e.get("recording").is_none()));
        for e in own {
            let mut named = all[at].clone();
            assert_eq!(named["recording"], f.as_str());
            named.as_object_mut().unwrap().remove("recording");
            assert_eq!(&named, e);
            at += 1;
        }
    }
    assert_eq!(at, all.len());
    // The summaries: an array, each naming its recording, equal but the
    // timings.
    let mut args = vec!["analyze"];
    args.extend(files.iter().map(String::as_str));
    args.push("--json");
    let strip = |s: &str| {
        let mut v = json(s);
        for r in v.as_array_mut().unwrap() {
            let r = r.as_object_mut().unwrap();
            assert!(r.remove("seconds").is_some());
            r.remove("seconds_per_million_samples");
        }
        v
    };
    let one = strip(&ok(&[args.as_slice(), &["--jobs", "1"]].concat()));
    let two = strip(&ok(&[args.as_slice(), &["--jobs", "2"]].concat()));
    assert_eq!(one, two);
    for (s, f) in one.as_array().unwrap().iter().zip(&files) {
        assert_eq!(s["recording"], f.as_str());
        let mut own = json(&ok(&["analyze", f, "--json"]));
        let own = own.as_object_mut().unwrap();
        own.remove("seconds");
        own.remove("seconds_per_million_samples");
        let mut s = s.clone();
        s.as_object_mut().unwrap().remove("recording");
        assert_eq!(&s, &serde_json::Value::Object(own.clone()));
    }
}

#[test]
fn a_folder_of_recordings_names_each_row_and_kinetics_reads_the_recordings_the_same_way() {
    let d = dir("folder");
    let files = recordings(&d);
    std::fs::write(d.join("notes.txt"), "not a recording").unwrap();
    let folder = d.to_str().unwrap();
    // Outside the folder (bfp kinetics reads a folder's .csv files too).
    let csv = dir("folder-out").join("events.csv");
    let out = ok(&[
        "analyze",
        folder,
        "--events",
        "--csv",
        csv.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert!(out.contains("3 recordings"), "{out}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("recording,stamp,cycle,contact_start"));
    let names: Vec<&str> = lines.map(|l| l.split(',').next().unwrap()).collect();
    let mut want = Vec::new();
    for f in &files {
        let n = json(&ok(&["analyze", f, "--events", "--json"]))
            .as_array()
            .unwrap()
            .len();
        // The folder's files, as expanded: folder/name.
        let expanded = Path::new(folder)
            .join(Path::new(f).file_name().unwrap())
            .display()
            .to_string();
        want.extend(std::iter::repeat_n(expanded, n));
    }
    assert_eq!(names, want);
    // The samples' CSV of several recordings: a recording column too.
    let samples = dir("folder-out").join("samples.csv");
    ok(&[
        "analyze",
        &files[0],
        &files[1],
        "--csv",
        samples.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&samples).unwrap();
    assert!(text.starts_with("recording,log_time,stamp"));
    assert!(text
        .lines()
        .nth(1)
        .unwrap()
        .starts_with(&format!("{},", files[0])));
    // bfp kinetics on the recordings = on the events CSV of them.
    let a = json(&ok(&["kinetics", folder, "--json"]));
    let b = json(&ok(&["kinetics", csv.to_str().unwrap(), "--json"]));
    for part in ["dfs", "clamp", "adhesion", "events"] {
        assert_eq!(a[part], b[part], "{part}");
    }
    assert!(a["events"].as_u64().unwrap() >= 9);
}

#[test]
fn one_output_bag_or_figure_for_several_recordings_is_refused() {
    let d = dir("refused");
    let files = recordings(&d);
    let out = d.join("out.mcap");
    let svg = d.join("out.svg");
    for extra in [
        ["-o", out.to_str().unwrap()],
        ["--plot", svg.to_str().unwrap()],
    ] {
        let (rc, _, err) = bfp(&["analyze", &files[0], &files[1], extra[0], extra[1]]);
        assert_eq!(rc, 2, "{err}");
        assert!(err.contains("take one recording, 2 given"), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
    assert!(!out.exists() && !svg.exists());
    let (rc, _, err) = bfp(&["analyze", &files[0], &files[1], "--jobs", "0"]);
    assert_eq!(rc, 2, "{err}");
    let empty = dir("empty");
    let (rc, _, err) = bfp(&["analyze", empty.to_str().unwrap()]);
    assert_eq!(rc, 2);
    assert!(err.contains("no .mcap files in the folder"), "{err}");
}
